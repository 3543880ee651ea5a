//! Plain-language descriptions of the device's refusals and faults, naming
//! the limit from the protocol crate that was broken.

use helmsman_protocol::limits::{
    FIELD_LIMIT_MT, MAX_FREQUENCY_HZ, MAX_PHASE_DEG, MAX_REPEAT, MAX_SEGMENT_US, MAX_TELEMETRY_HZ,
    MIN_FREQUENCY_HZ,
};
use helmsman_protocol::{Fault, Field, NackReason, Shape, Waveform};

/// A one-line description of why a request (or a script value) was refused.
pub fn nack(reason: &NackReason) -> String {
    match *reason {
        NackReason::UnknownMessage => "the device does not know this message".into(),
        NackReason::MalformedMessage => {
            "the device knows this message but its fields did not decode (truncated, a value out of its encoding, or bytes left over)".into()
        }
        NackReason::VersionMismatch { device } => format!(
            "the device speaks protocol version {device}, this host speaks {}",
            helmsman_protocol::PROTOCOL_VERSION
        ),
        NackReason::BadSequence => {
            "the request does not fit the device's current exchange (out of sequence)".into()
        }
        NackReason::LimitExceeded {
            axis,
            requested_mt,
            limit_mt,
        } => format!(
            "field limit exceeded on {axis}: {requested_mt} mT requested, the {axis}-axis limit is {limit_mt} mT either way"
        ),
        NackReason::MagnitudeExceeded {
            requested_mt,
            limit_mt,
        } => format!(
            "field magnitude limit exceeded: |B| up to {requested_mt} mT requested, the limit is {limit_mt} mT"
        ),
        NackReason::SlewExceeded {
            axis,
            requested_mt_per_s,
            limit_mt_per_s,
        } => format!(
            "slew limit exceeded on {axis}: {requested_mt_per_s} mT/s requested, the limit is {limit_mt_per_s} mT/s"
        ),
        NackReason::InvalidValue { field, axis } => {
            let on = axis.map(|a| format!(" on {a}")).unwrap_or_default();
            format!("invalid {}{on}: {}", field_name(field), field_range(field))
        }
        NackReason::ProgramTooLarge { capacity } => {
            format!("program too large: the device stores at most {capacity} segments")
        }
        NackReason::ChecksumMismatch { expected, computed } => format!(
            "program checksum mismatch (announced {expected:#010x}, received {computed:#010x}): the upload was damaged"
        ),
        NackReason::IncompleteProgram { missing } => {
            format!("program incomplete: segment {missing} never arrived")
        }
        NackReason::NoProgram { id } => format!("the device has no committed program {id}"),
        NackReason::Busy => "the device is busy (a program is running)".into(),
        NackReason::Faulted { fault: f } => {
            format!("a fault is latched ({}); clear it first", fault(&f))
        }
    }
}

/// `reason` with the requested field of a [`NackReason::LimitExceeded`]
/// given its sign: the protocol compares magnitudes and reports one, but a
/// user who asked for -25.1 mT must read -25.1 mT. `w` is the waveform the
/// refusal is about.
pub fn signed(reason: NackReason, w: &Waveform) -> NackReason {
    match reason {
        NackReason::LimitExceeded {
            axis,
            requested_mt,
            limit_mt,
        } => NackReason::LimitExceeded {
            axis,
            requested_mt: signed_peak_mt(w).unwrap_or(requested_mt),
            limit_mt,
        },
        other => other,
    }
}

/// The value of `w` furthest from zero, with its sign (`None` when not
/// finite).
pub fn signed_peak_mt(w: &Waveform) -> Option<f32> {
    let (a, o) = (w.amplitude_mt, w.offset_mt);
    let candidates = match w.shape {
        Shape::Constant => [o, o],
        Shape::Square { .. } | Shape::Sine => [o + a.abs(), o - a.abs()],
        Shape::Ramp => [o, o + a],
    };
    let v = if candidates[0].abs() >= candidates[1].abs() {
        candidates[0]
    } else {
        candidates[1]
    };
    v.is_finite().then_some(v)
}

/// The name of the protocol limit a refusal is about, e.g.
/// `FIELD_LIMIT_MT[x] = 30 mT`, when it is one of the protocol's constants.
pub fn limit_name(reason: &NackReason) -> Option<String> {
    match *reason {
        NackReason::LimitExceeded { axis, limit_mt, .. } => {
            let rig = FIELD_LIMIT_MT[axis.index()];
            if limit_mt == rig {
                Some(format!("FIELD_LIMIT_MT[{axis}] = {rig} mT"))
            } else {
                Some(format!("device limit on {axis} = {limit_mt} mT"))
            }
        }
        NackReason::InvalidValue { field, .. } => match field {
            Field::Frequency => Some(format!(
                "MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ = {MIN_FREQUENCY_HZ}..={MAX_FREQUENCY_HZ} Hz"
            )),
            Field::Phase => Some(format!("MAX_PHASE_DEG = {MAX_PHASE_DEG} deg")),
            Field::Duration => Some(format!("MAX_SEGMENT_US = {MAX_SEGMENT_US} us")),
            Field::Repeat => Some(format!("MAX_REPEAT = {MAX_REPEAT}")),
            Field::TelemetryRate => Some(format!("MAX_TELEMETRY_HZ = {MAX_TELEMETRY_HZ}")),
            _ => None,
        },
        _ => None,
    }
}

fn field_name(field: Field) -> &'static str {
    match field {
        Field::Amplitude => "amplitude",
        Field::Offset => "offset",
        Field::Frequency => "frequency",
        Field::Phase => "phase",
        Field::Duty => "duty cycle",
        Field::Duration => "duration",
        Field::Repeat => "repeat count",
        Field::SegmentCount => "segment count",
        Field::SegmentIndex => "segment index",
        Field::TelemetryRate => "telemetry rate",
    }
}

fn field_range(field: Field) -> String {
    match field {
        Field::Amplitude => {
            "must be a finite number of mT (and zero for a constant)".into()
        }
        Field::Offset => "must be a finite number of mT".into(),
        Field::Frequency => format!(
            "must be between {MIN_FREQUENCY_HZ} Hz and {MAX_FREQUENCY_HZ} Hz for a square wave, sine or ramp"
        ),
        Field::Phase => format!(
            "must be within +-{MAX_PHASE_DEG} deg (and zero for a constant or ramp)"
        ),
        Field::Duty => "must be strictly between 0 and 1".into(),
        Field::Duration => format!(
            "must be more than 0 and at most {} s",
            MAX_SEGMENT_US as f64 / 1e6
        ),
        Field::Repeat => format!("must be between 1 and {MAX_REPEAT}"),
        Field::SegmentCount => "is not one the device accepts".into(),
        Field::SegmentIndex => "is past the announced segment count".into(),
        Field::TelemetryRate => format!("must be at most {MAX_TELEMETRY_HZ} Hz"),
    }
}

/// A one-line description of a latched fault.
pub fn fault(fault: &Fault) -> String {
    match *fault {
        Fault::EmergencyStop => "emergency stop".into(),
        Fault::LinkLost => {
            "link lost: no command or heartbeat from the host within the watchdog timeout".into()
        }
        Fault::Overcurrent { axis } => format!("overcurrent on {axis}"),
        Fault::OverTemperature { axis } => format!("coil over temperature on {axis}"),
        Fault::TrackingError { axis } => {
            format!("current on {axis} did not follow its setpoint (open coil or stuck driver)")
        }
        Fault::TickOverrun => "control ticks fell behind their timer".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::Axis;

    #[test]
    fn limit_refusals_name_the_protocol_constant() {
        let reason = Waveform::constant(30.1).check(Axis::X).unwrap_err();
        assert!(nack(&reason).contains("30.1 mT requested"));
        let w = Waveform::constant(-30.1);
        let reason = signed(w.check(Axis::X).unwrap_err(), &w);
        assert!(
            nack(&reason).contains("-30.1 mT requested"),
            "{}",
            nack(&reason)
        );
        let w = Waveform::sine(10.0, 1.0, 0.0);
        let w = Waveform {
            offset_mt: -21.0,
            ..w
        };
        assert_eq!(signed_peak_mt(&w), Some(-31.0));
        assert_eq!(
            limit_name(&reason).as_deref(),
            Some("FIELD_LIMIT_MT[x] = 30 mT")
        );
        let slower = NackReason::LimitExceeded {
            axis: Axis::Y,
            requested_mt: 21.0,
            limit_mt: 20.0,
        };
        assert_eq!(
            limit_name(&slower).as_deref(),
            Some("device limit on y = 20 mT")
        );
    }
}
