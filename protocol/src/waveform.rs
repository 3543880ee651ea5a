//! Per-axis waveforms and the peak-field check that device and host share.

use serde::{Deserialize, Serialize};

use crate::limits::{FIELD_LIMIT_MT, MAX_FREQUENCY_HZ, MAX_PHASE_DEG, MIN_FREQUENCY_HZ};
use crate::message::{Field, NackReason};
use crate::Axis;

/// The shape of one axis's waveform. On the wire: `0` Constant, `1` Square
/// (followed by its duty cycle as an `f32`), `2` Sine, `3` Ramp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// `B = offset`. Amplitude, frequency and phase must be zero.
    Constant,
    /// `B = offset + amplitude` while the cycle position `frac(f t + phase/360)`
    /// is below `duty`, `offset - amplitude` after it. `0 < duty < 1`.
    Square {
        /// Fraction of each period spent at the high level.
        duty: f32,
    },
    /// `B = offset + amplitude * sin(2 pi f t + phase)`.
    Sine,
    /// A single linear ramp: `B = offset + amplitude * min(1, f t)`, from
    /// `offset` to `offset + amplitude` over `1/f` seconds, then held.
    /// Phase must be zero.
    Ramp,
}

/// One axis's waveform: a shape with amplitude, offset, frequency and phase.
///
/// Time `t` counts from the start of the segment (or of the `SetWaveforms`
/// command), on the same tick for all three axes, so axes are phase-coherent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waveform {
    /// The shape.
    pub shape: Shape,
    /// Amplitude in mT (may be negative).
    pub amplitude_mt: f32,
    /// Offset in mT.
    pub offset_mt: f32,
    /// Frequency in Hz (for a ramp, one over its duration).
    pub frequency_hz: f32,
    /// Phase in degrees, `-360..=360`.
    pub phase_deg: f32,
}

impl Waveform {
    /// Zero field.
    pub const ZERO: Waveform = Waveform::constant(0.0);

    /// A constant field of `value_mt`.
    pub const fn constant(value_mt: f32) -> Waveform {
        Waveform {
            shape: Shape::Constant,
            amplitude_mt: 0.0,
            offset_mt: value_mt,
            frequency_hz: 0.0,
            phase_deg: 0.0,
        }
    }

    /// A sine of the given amplitude, frequency and phase around zero.
    pub const fn sine(amplitude_mt: f32, frequency_hz: f32, phase_deg: f32) -> Waveform {
        Waveform {
            shape: Shape::Sine,
            amplitude_mt,
            offset_mt: 0.0,
            frequency_hz,
            phase_deg,
        }
    }

    /// A square wave between `+amplitude` and `-amplitude`, 50 % duty.
    pub const fn square(amplitude_mt: f32, frequency_hz: f32, phase_deg: f32) -> Waveform {
        Waveform {
            shape: Shape::Square { duty: 0.5 },
            amplitude_mt,
            offset_mt: 0.0,
            frequency_hz,
            phase_deg,
        }
    }

    /// A linear ramp from `from_mt` to `to_mt` over `duration_s`, then held.
    ///
    /// A non-positive or non-finite duration gives a waveform that
    /// [`Waveform::check`] refuses.
    pub fn ramp(from_mt: f32, to_mt: f32, duration_s: f32) -> Waveform {
        Waveform {
            shape: Shape::Ramp,
            amplitude_mt: to_mt - from_mt,
            offset_mt: from_mt,
            frequency_hz: 1.0 / duration_s,
            phase_deg: 0.0,
        }
    }

    /// The largest |B| this waveform reaches, in mT.
    ///
    /// This is the number compared with the axis limit. Non-finite inputs give
    /// a non-finite peak (and [`Waveform::check`] refuses them first).
    pub fn peak_mt(&self) -> f32 {
        let a = abs(self.amplitude_mt);
        let o = abs(self.offset_mt);
        match self.shape {
            Shape::Constant => o,
            Shape::Square { .. } | Shape::Sine => o + a,
            Shape::Ramp => {
                let end = abs(self.offset_mt + self.amplitude_mt);
                if end > o {
                    end
                } else {
                    o
                }
            }
        }
    }

    /// The steepest slope of the ideal waveform in mT/s, or `None` for a
    /// square wave, whose edges are steps shaped by the device's slew limiter.
    pub fn max_slope_mt_per_s(&self) -> Option<f32> {
        let a = abs(self.amplitude_mt);
        match self.shape {
            Shape::Constant => Some(0.0),
            Shape::Sine => Some(core::f32::consts::TAU * self.frequency_hz * a),
            Shape::Ramp => Some(self.frequency_hz * a),
            Shape::Square { .. } => None,
        }
    }

    /// Checks this waveform for `axis` against the rig's hard limit
    /// ([`FIELD_LIMIT_MT`]). See [`Waveform::check_against`].
    pub fn check(&self, axis: Axis) -> Result<(), NackReason> {
        self.check_against(axis, *axis.of(&FIELD_LIMIT_MT))
    }

    /// Checks every value of this waveform and its peak against `limit_mt`.
    ///
    /// Refuses, in this order: a non-finite value or one out of range
    /// ([`NackReason::InvalidValue`] naming the field and axis), then a peak
    /// above the limit ([`NackReason::LimitExceeded`]). Nothing is clipped.
    pub fn check_against(&self, axis: Axis, limit_mt: f32) -> Result<(), NackReason> {
        let bad = |field| {
            Err(NackReason::InvalidValue {
                field,
                axis: Some(axis),
            })
        };
        if !self.amplitude_mt.is_finite() {
            return bad(Field::Amplitude);
        }
        if !self.offset_mt.is_finite() {
            return bad(Field::Offset);
        }
        if !self.frequency_hz.is_finite() {
            return bad(Field::Frequency);
        }
        if !self.phase_deg.is_finite() || abs(self.phase_deg) > MAX_PHASE_DEG {
            return bad(Field::Phase);
        }
        let periodic_frequency_ok =
            (MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ).contains(&self.frequency_hz);
        match self.shape {
            Shape::Constant => {
                if self.amplitude_mt != 0.0 {
                    return bad(Field::Amplitude);
                }
                if self.frequency_hz != 0.0 {
                    return bad(Field::Frequency);
                }
                if self.phase_deg != 0.0 {
                    return bad(Field::Phase);
                }
            }
            Shape::Square { duty } => {
                if !(duty > 0.0 && duty < 1.0) {
                    return bad(Field::Duty);
                }
                if !periodic_frequency_ok {
                    return bad(Field::Frequency);
                }
            }
            Shape::Sine => {
                if !periodic_frequency_ok {
                    return bad(Field::Frequency);
                }
            }
            Shape::Ramp => {
                if !periodic_frequency_ok {
                    return bad(Field::Frequency);
                }
                if self.phase_deg != 0.0 {
                    return bad(Field::Phase);
                }
            }
        }
        let peak = self.peak_mt();
        if peak > limit_mt {
            return Err(NackReason::LimitExceeded {
                axis,
                requested_mt: peak,
                limit_mt,
            });
        }
        Ok(())
    }
}

/// Checks all three axes of a field command; the first refusal wins.
pub fn check_axes(axes: &[Waveform; 3]) -> Result<(), NackReason> {
    for axis in Axis::ALL {
        axis.of(axes).check(axis)?;
    }
    Ok(())
}

/// `f32::abs` is not in `core` on every toolchain this crate supports.
fn abs(x: f32) -> f32 {
    if x < 0.0 {
        -x
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_inclusive_and_named() {
        assert!(Waveform::constant(30.0).check(Axis::X).is_ok());
        assert!(Waveform::constant(-25.0).check(Axis::Y).is_ok());
        assert!(Waveform::constant(14.9).check(Axis::Z).is_ok());
        assert_eq!(
            Waveform::constant(15.1).check(Axis::Z),
            Err(NackReason::LimitExceeded {
                axis: Axis::Z,
                requested_mt: 15.1,
                limit_mt: 15.0
            })
        );
        // A sine's peak is offset plus amplitude.
        let w = Waveform {
            offset_mt: 10.0,
            ..Waveform::sine(20.5, 2.0, 0.0)
        };
        assert!(matches!(
            w.check(Axis::X),
            Err(NackReason::LimitExceeded { axis: Axis::X, .. })
        ));
    }

    /// The next `f32` above `x` (for a finite `x > 0`).
    fn above(x: f32) -> f32 {
        f32::from_bits(x.to_bits() + 1)
    }

    #[test]
    fn each_hard_limit_is_accepted_and_the_next_value_above_it_refused() {
        for axis in Axis::ALL {
            let limit = *axis.of(&FIELD_LIMIT_MT);
            assert!(Waveform::constant(limit).check(axis).is_ok(), "{axis}");
            assert!(Waveform::constant(-limit).check(axis).is_ok(), "{axis}");
            assert_eq!(
                Waveform::constant(-above(limit)).check(axis),
                Err(NackReason::LimitExceeded {
                    axis,
                    requested_mt: above(limit),
                    limit_mt: limit
                })
            );
        }
    }

    #[test]
    fn check_axes_refuses_any_axis_over_its_limit_and_names_the_first() {
        let ok = [
            Waveform::constant(30.0),
            Waveform::sine(25.0, 1.0, 0.0),
            Waveform::constant(-15.0),
        ];
        assert_eq!(check_axes(&ok), Ok(()));
        // 25.5 mT: within x's 30 mT, past y's 25 and z's 15.
        for (i, refused) in [(0, None), (1, Some(Axis::Y)), (2, Some(Axis::Z))] {
            let mut over = ok;
            over[i] = Waveform::constant(25.5);
            match (check_axes(&over), refused) {
                (Ok(()), None) => {}
                (Err(NackReason::LimitExceeded { axis, .. }), Some(a)) if axis == a => {}
                (other, _) => panic!("axis {i}: {other:?}"),
            }
        }
        // Two axes refused: the first in x, y, z order is named.
        let both = [
            Waveform::constant(31.0),
            ok[1],
            Waveform::constant(f32::NAN),
        ];
        assert!(matches!(
            check_axes(&both),
            Err(NackReason::LimitExceeded { axis: Axis::X, .. })
        ));
    }

    #[test]
    fn phase_duty_and_frequency_are_accepted_up_to_their_bounds() {
        let field_of = |w: Waveform| match w.check(Axis::Y) {
            Err(NackReason::InvalidValue { field, axis }) => {
                assert_eq!(axis, Some(Axis::Y));
                Some(field)
            }
            Ok(()) => None,
            other => panic!("expected InvalidValue, got {other:?}"),
        };
        for p in [MAX_PHASE_DEG, -MAX_PHASE_DEG] {
            assert_eq!(field_of(Waveform::sine(1.0, 1.0, p)), None, "{p}");
            assert_eq!(field_of(Waveform::square(1.0, 1.0, p)), None, "{p}");
        }
        for p in [above(MAX_PHASE_DEG), -above(MAX_PHASE_DEG)] {
            assert_eq!(field_of(Waveform::sine(1.0, 1.0, p)), Some(Field::Phase));
        }
        let square = |duty| Waveform {
            shape: Shape::Square { duty },
            ..Waveform::square(1.0, 1.0, 0.0)
        };
        for duty in [0.0, -0.0, 1.0, -0.5, 1.5, f32::NAN] {
            assert_eq!(field_of(square(duty)), Some(Field::Duty), "{duty}");
        }
        for duty in [f32::MIN_POSITIVE, 0.5, 1.0 - f32::EPSILON / 2.0] {
            assert_eq!(field_of(square(duty)), None, "{duty}");
        }
        for f in [MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ] {
            assert_eq!(field_of(Waveform::sine(1.0, f, 0.0)), None, "{f}");
            assert_eq!(field_of(Waveform::square(1.0, f, 0.0)), None, "{f}");
        }
        for f in [MIN_FREQUENCY_HZ * 0.999, above(MAX_FREQUENCY_HZ)] {
            assert_eq!(
                field_of(Waveform::sine(1.0, f, 0.0)),
                Some(Field::Frequency)
            );
        }
    }

    #[test]
    fn ramp_peak_is_the_larger_end() {
        assert_eq!(Waveform::ramp(0.0, 30.0, 0.75).peak_mt(), 30.0);
        assert_eq!(Waveform::ramp(-20.0, 5.0, 1.0).peak_mt(), 20.0);
        assert!(Waveform::ramp(0.0, 30.0, 0.75).check(Axis::X).is_ok());
        assert!(Waveform::ramp(0.0, -30.0, 0.75).check(Axis::Y).is_err());
    }

    #[test]
    fn non_finite_and_out_of_range_values_are_refused() {
        let field_of = |w: Waveform| match w.check(Axis::X) {
            Err(NackReason::InvalidValue { field, axis }) => {
                assert_eq!(axis, Some(Axis::X));
                field
            }
            other => panic!("expected InvalidValue, got {other:?}"),
        };
        assert_eq!(field_of(Waveform::constant(f32::NAN)), Field::Offset);
        assert_eq!(
            field_of(Waveform::sine(f32::INFINITY, 1.0, 0.0)),
            Field::Amplitude
        );
        assert_eq!(field_of(Waveform::sine(1.0, 0.0, 0.0)), Field::Frequency);
        assert_eq!(field_of(Waveform::sine(1.0, 1e6, 0.0)), Field::Frequency);
        assert_eq!(field_of(Waveform::sine(1.0, 1.0, 400.0)), Field::Phase);
        assert_eq!(field_of(Waveform::ramp(0.0, 1.0, 0.0)), Field::Frequency);
        let mut sq = Waveform::square(1.0, 2.0, 0.0);
        sq.shape = Shape::Square { duty: 1.0 };
        assert_eq!(field_of(sq), Field::Duty);
        let mut c = Waveform::constant(1.0);
        c.amplitude_mt = 2.0;
        assert_eq!(field_of(c), Field::Amplitude);
    }
}
