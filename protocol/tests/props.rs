//! Property tests: round trips of arbitrary messages, and arbitrary bytes
//! into the decoder (no panic, no message from anything but a real frame).

use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::message::*;
use helmsman_protocol::*;
use proptest::prelude::*;

fn axis() -> impl Strategy<Value = Axis> {
    prop_oneof![Just(Axis::X), Just(Axis::Y), Just(Axis::Z)]
}

fn f() -> impl Strategy<Value = f32> {
    // Every bit pattern, NaNs and infinities included: framing must carry
    // them unchanged (refusing them is the limit check's job, not the wire's).
    any::<u32>().prop_map(f32::from_bits)
}

fn waveform() -> impl Strategy<Value = Waveform> {
    let shape = prop_oneof![
        Just(Shape::Constant),
        f().prop_map(|duty| Shape::Square { duty }),
        Just(Shape::Sine),
        Just(Shape::Ramp),
    ];
    (shape, f(), f(), f(), f()).prop_map(|(shape, a, o, fr, p)| Waveform {
        shape,
        amplitude_mt: a,
        offset_mt: o,
        frequency_hz: fr,
        phase_deg: p,
    })
}

fn segment() -> impl Strategy<Value = Segment> {
    (
        any::<u32>(),
        any::<u16>(),
        [waveform(), waveform(), waveform()],
    )
        .prop_map(|(duration_us, repeat, axes)| Segment {
            duration_us,
            repeat,
            axes,
        })
}

fn host_message() -> impl Strategy<Value = HostMessage> {
    prop_oneof![
        any::<u8>().prop_map(|version| HostMessage::Hello { version }),
        Just(HostMessage::Ping),
        [waveform(), waveform(), waveform()].prop_map(|axes| HostMessage::SetWaveforms { axes }),
        (any::<u32>(), any::<u16>(), any::<u32>()).prop_map(|(id, segments, checksum)| {
            HostMessage::ProgramBegin {
                id,
                segments,
                checksum,
            }
        }),
        (any::<u16>(), segment())
            .prop_map(|(index, segment)| HostMessage::ProgramSegment { index, segment }),
        any::<u32>().prop_map(|id| HostMessage::ProgramCommit { id }),
        (any::<u32>(), prop::option::of(any::<u64>())).prop_map(|(id, at)| HostMessage::Run {
            id,
            start: at.map_or(Start::Now, Start::AtTick),
        }),
        Just(HostMessage::Stop),
        Just(HostMessage::EmergencyStop),
        Just(HostMessage::ClearFault),
        Just(HostMessage::GetStatus),
        any::<u16>().prop_map(|rate_hz| HostMessage::Subscribe { rate_hz }),
        Just(HostMessage::Heartbeat),
    ]
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        Just(Fault::EmergencyStop),
        Just(Fault::LinkLost),
        axis().prop_map(|axis| Fault::Overcurrent { axis }),
        axis().prop_map(|axis| Fault::OverTemperature { axis }),
        axis().prop_map(|axis| Fault::TrackingError { axis }),
        Just(Fault::TickOverrun),
    ]
}

fn state() -> impl Strategy<Value = State> {
    prop_oneof![
        Just(State::Idle),
        Just(State::Holding),
        Just(State::Armed),
        Just(State::Running),
        Just(State::RampingDown),
        Just(State::Faulted),
    ]
}

fn field() -> impl Strategy<Value = Field> {
    prop_oneof![
        Just(Field::Amplitude),
        Just(Field::Offset),
        Just(Field::Frequency),
        Just(Field::Phase),
        Just(Field::Duty),
        Just(Field::Duration),
        Just(Field::Repeat),
        Just(Field::SegmentCount),
        Just(Field::SegmentIndex),
        Just(Field::TelemetryRate),
    ]
}

fn nack() -> impl Strategy<Value = NackReason> {
    prop_oneof![
        Just(NackReason::UnknownMessage),
        Just(NackReason::MalformedMessage),
        any::<u8>().prop_map(|device| NackReason::VersionMismatch { device }),
        Just(NackReason::BadSequence),
        (axis(), f(), f()).prop_map(|(axis, requested_mt, limit_mt)| {
            NackReason::LimitExceeded {
                axis,
                requested_mt,
                limit_mt,
            }
        }),
        (f(), f()).prop_map(|(requested_mt, limit_mt)| NackReason::MagnitudeExceeded {
            requested_mt,
            limit_mt
        }),
        (axis(), f(), f()).prop_map(|(axis, r, l)| NackReason::SlewExceeded {
            axis,
            requested_mt_per_s: r,
            limit_mt_per_s: l
        }),
        (field(), prop::option::of(axis()))
            .prop_map(|(field, axis)| NackReason::InvalidValue { field, axis }),
        any::<u16>().prop_map(|capacity| NackReason::ProgramTooLarge { capacity }),
        (any::<u32>(), any::<u32>())
            .prop_map(|(expected, computed)| NackReason::ChecksumMismatch { expected, computed }),
        any::<u16>().prop_map(|missing| NackReason::IncompleteProgram { missing }),
        any::<u32>().prop_map(|id| NackReason::NoProgram { id }),
        Just(NackReason::Busy),
        fault().prop_map(|fault| NackReason::Faulted { fault }),
    ]
}

fn text<const N: usize>() -> impl Strategy<Value = heapless::String<N>> {
    proptest::string::string_regex(&format!(".{{0,{}}}", N / 4))
        .unwrap()
        .prop_filter_map("fits", |s| heapless::String::try_from(s.as_str()).ok())
}

fn record() -> impl Strategy<Value = FaultRecord> {
    (fault(), any::<u64>()).prop_map(|(fault, tick)| FaultRecord { fault, tick })
}

fn device_message() -> impl Strategy<Value = DeviceMessage> {
    let info = (
        text::<24>(),
        text::<16>(),
        any::<u8>(),
        [f(), f(), f()],
        [f(), f(), f()],
        [f(), f(), f()],
        prop::option::of(f()),
        (any::<u32>(), any::<u16>(), any::<u32>(), any::<u32>()),
    )
        .prop_map(
            |(firmware, firmware_version, protocol_version, limits_mt, slew, k, mag, rest)| Info {
                firmware,
                firmware_version,
                protocol_version,
                limits_mt,
                slew_mt_per_s: slew,
                field_per_current_mt_per_a: k,
                magnitude_limit_mt: mag,
                tick_hz: rest.0,
                program_capacity: rest.1,
                watchdog_ms: rest.2,
                capabilities: rest.3,
            },
        );
    let status = (
        any::<u64>(),
        state(),
        prop::option::of(record()),
        prop::option::of(any::<u32>()),
        prop::option::of(any::<u16>()),
        [[f(), f(), f()], [f(), f(), f()], [f(), f(), f()]],
        any::<[u32; 5]>(),
    )
        .prop_map(|(tick, state, fault, program, segment, v, n)| Status {
            tick,
            state,
            fault,
            program,
            segment,
            setpoint_mt: v[0],
            current_a: v[1],
            temperature_rise_k: v[2],
            further_faults: n[0],
            tick_backlog: n[1],
            worst_tick_backlog: n[2],
            rx_overflows: n[3],
            rx_errors: n[4],
        });
    let telemetry = (
        any::<u64>(),
        state(),
        prop::option::of(any::<u16>()),
        [f(), f(), f()],
        [f(), f(), f()],
    )
        .prop_map(|(tick, state, segment, setpoint_mt, current_a)| Telemetry {
            tick,
            state,
            segment,
            setpoint_mt,
            current_a,
        });
    prop_oneof![
        Just(DeviceMessage::Ack),
        nack().prop_map(DeviceMessage::Nack),
        info.prop_map(DeviceMessage::Info),
        status.prop_map(DeviceMessage::Status),
        telemetry.prop_map(DeviceMessage::Telemetry),
        record().prop_map(DeviceMessage::Fault),
    ]
}

/// Encodes, decodes and re-encodes; the bytes must be identical (which also
/// covers NaN payloads, where `==` on the message would not).
fn round_trip<M>(seq: u16, m: &M) -> Result<(), TestCaseError>
where
    M: serde::Serialize + serde::de::DeserializeOwned + helmsman_protocol::Kinds,
{
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(seq, m, &mut wire).expect("every message fits a frame");
    prop_assert_eq!(wire[n - 1], 0);
    prop_assert!(!wire[..n - 1].contains(&0));
    let mut d = Decoder::new();
    let mut got = Vec::new();
    for &b in &wire[..n] {
        if let Some(r) = d.push::<M>(b) {
            got.push(r);
        }
    }
    prop_assert_eq!(got.len(), 1);
    let frame = got.pop().unwrap().expect("decodes");
    prop_assert_eq!(frame.seq, seq);
    let mut again = [0u8; MAX_FRAME_LEN];
    let n2 = frame::encode(seq, &frame.message, &mut again).unwrap();
    prop_assert_eq!(&wire[..n], &again[..n2]);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn host_messages_round_trip(seq in any::<u16>(), m in host_message()) {
        round_trip(seq, &m)?;
    }

    #[test]
    fn device_messages_round_trip(seq in any::<u16>(), m in device_message()) {
        round_trip(seq, &m)?;
    }

    #[test]
    fn random_bytes_never_decode_and_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let mut d = Decoder::new();
        for &b in &bytes {
            if let Some(r) = d.push::<HostMessage>(b) {
                prop_assert!(r.is_err(), "random bytes decoded to {:?}", r);
            }
        }
    }

    #[test]
    fn a_frame_after_junk_is_received_intact(
        junk in prop::collection::vec(any::<u8>(), 0..600),
        seq in any::<u16>(),
        m in host_message(),
    ) {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, &m, &mut wire).unwrap();
        let mut d = Decoder::new();
        let mut got = Vec::new();
        // A leading delimiter ends whatever the junk left open.
        for &b in junk.iter().chain([0u8].iter()).chain(wire[..n].iter()) {
            if let Some(r) = d.push::<HostMessage>(b) {
                got.push(r);
            }
        }
        let last = got.pop().expect("the frame ends with a delimiter");
        prop_assert!(got.iter().all(|r| r.is_err()));
        let f = last.expect("the frame decodes");
        prop_assert_eq!(f.seq, seq);
    }

    #[test]
    fn corrupted_frames_are_rejected(
        seq in any::<u16>(),
        m in host_message(),
        pos in any::<prop::sample::Index>(),
        mask in 1u8..=255,
    ) {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, &m, &mut wire).unwrap();
        let i = pos.index(n);
        let mut bad = wire[..n].to_vec();
        bad[i] ^= mask;
        bad.push(0);
        let mut d = Decoder::new();
        for &b in &bad {
            if let Some(r) = d.push::<HostMessage>(b) {
                // A change inside the COBS data is a burst of at most 8 bits
                // in the raw frame (always caught by CRC-32); a changed code
                // byte moves zeros around, caught with probability 1 - 2^-32.
                prop_assert!(r.is_err(), "byte {} ^ {:#04x} accepted: {:?}", i, mask, r);
            }
        }
    }
}
