//! The waveform engine: one axis's waveform evaluated at a tick, from
//! integer phase accumulators (DDS).
//!
//! A waveform's phase is a `u64` fraction of a turn. Its increment per tick
//! is `round(f / tick_hz * 2^64)`, so at 10 kHz the frequency step is
//! `10^4 / 2^64` Hz (5e-16 Hz), far below the 1 mHz the protocol can ask
//! for. The phase at tick `n` is computed in closed form,
//! `phase0 + n * increment` (wrapping), never accumulated from float steps:
//! it is exact at any `n` (10^9 ticks included), and axes started on the
//! same tick with the same frequency keep their phase difference exactly.

use helmsman_protocol::{Shape, Waveform};

use crate::sine;

/// 2^64 as `f64`.
const TWO_POW_64: f64 = 18_446_744_073_709_551_616.0;

/// Phase increment per tick for `frequency_hz` at `tick_hz`:
/// `round(f / tick_hz * 2^64)`, saturating at `u64::MAX` for `f >= tick_hz`
/// and zero for a non-positive or non-finite frequency.
pub fn increment(frequency_hz: f32, tick_hz: u32) -> u64 {
    let f = frequency_hz as f64;
    if !f.is_finite() || f <= 0.0 {
        return 0;
    }
    // The cast saturates: a ratio of one or more gives u64::MAX.
    libm::round(f / tick_hz.max(1) as f64 * TWO_POW_64) as u64
}

/// A fraction of a turn (`turns`, any finite value, wrapped into `[0, 1)`)
/// as a `u64` phase, rounded to the nearest step.
pub fn phase_of_turns(turns: f64) -> u64 {
    if !turns.is_finite() {
        return 0;
    }
    let frac = turns - libm::floor(turns);
    let scaled = libm::round(frac * TWO_POW_64);
    if scaled >= TWO_POW_64 {
        0
    } else {
        scaled as u64
    }
}

/// One axis's waveform, prepared for evaluation at any tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Generator {
    kind: Kind,
    amplitude: f32,
    offset: f32,
    /// Phase at tick zero.
    phase0: u64,
    /// Phase step per tick.
    increment: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Constant,
    /// High while the phase half a tick later is below `duty`.
    Square {
        duty: u64,
    },
    Sine,
    Ramp,
}

impl Generator {
    /// Zero field.
    pub const ZERO: Generator = Generator {
        kind: Kind::Constant,
        amplitude: 0.0,
        offset: 0.0,
        phase0: 0,
        increment: 0,
    };

    /// Prepares `w` for a control rate of `tick_hz`. The waveform should
    /// have passed [`Waveform::check_against`]; an unchecked one still gives
    /// finite or well-defined values, never a panic.
    pub fn new(w: &Waveform, tick_hz: u32) -> Generator {
        let kind = match w.shape {
            Shape::Constant => Kind::Constant,
            Shape::Square { duty } => Kind::Square {
                duty: phase_of_turns(duty.clamp(0.0, 1.0) as f64).max(1),
            },
            Shape::Sine => Kind::Sine,
            Shape::Ramp => Kind::Ramp,
        };
        let phase0 = match kind {
            Kind::Ramp | Kind::Constant => 0,
            _ => phase_of_turns(w.phase_deg as f64 / 360.0),
        };
        Generator {
            kind,
            amplitude: w.amplitude_mt,
            offset: w.offset_mt,
            phase0,
            increment: increment(w.frequency_hz, tick_hz),
        }
    }

    /// The phase (fraction of a turn times 2^64) `n` ticks after the start.
    #[inline]
    pub fn phase_at(&self, n: u64) -> u64 {
        self.phase0.wrapping_add(self.increment.wrapping_mul(n))
    }

    /// The phase increment per tick.
    pub fn increment(&self) -> u64 {
        self.increment
    }

    /// The field in mT `n` ticks after the waveform's start.
    ///
    /// A square wave shows at tick `n` the level the exact wave has half a
    /// tick later, so each edge lands on the tick nearest its exact time.
    /// A ramp is exact at the tick: `offset + amplitude * min(1, f n / tick_hz)`.
    #[inline]
    pub fn value(&self, n: u64) -> f32 {
        match self.kind {
            Kind::Constant => self.offset,
            Kind::Sine => {
                let s = sine::sin((self.phase_at(n) >> 32) as u32);
                self.offset + self.amplitude * s
            }
            Kind::Square { duty } => {
                let mid = self.phase_at(n).wrapping_add(self.increment / 2);
                if mid < duty {
                    self.offset + self.amplitude
                } else {
                    self.offset - self.amplitude
                }
            }
            Kind::Ramp => {
                let progress = n as u128 * self.increment as u128;
                let fraction = if progress >= 1u128 << 64 {
                    1.0
                } else {
                    (progress as u64) as f32 * (1.0 / TWO_POW_64 as f32)
                };
                self.offset + self.amplitude * fraction
            }
        }
    }

    /// Whether this generator is identically zero.
    pub fn is_zero(&self) -> bool {
        match self.kind {
            Kind::Constant => self.offset == 0.0,
            _ => self.offset == 0.0 && self.amplitude == 0.0,
        }
    }
}

/// The generators of the three axes, started on the same tick.
pub fn generators(axes: &[Waveform; 3], tick_hz: u32) -> [Generator; 3] {
    [
        Generator::new(&axes[0], tick_hz),
        Generator::new(&axes[1], tick_hz),
        Generator::new(&axes[2], tick_hz),
    ]
}

/// The three axes' values `n` ticks after their common start.
#[inline]
pub fn values(gens: &[Generator; 3], n: u64) -> [f32; 3] {
    [gens[0].value(n), gens[1].value(n), gens[2].value(n)]
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    const TICK: u32 = 10_000;

    /// The exact waveform at time `t` seconds, in f64, from the protocol's
    /// definitions.
    fn reference(w: &Waveform, t: f64) -> f64 {
        let a = w.amplitude_mt as f64;
        let o = w.offset_mt as f64;
        let f = w.frequency_hz as f64;
        let ph = w.phase_deg as f64 / 360.0;
        match w.shape {
            Shape::Constant => o,
            Shape::Sine => o + a * (core::f64::consts::TAU * (f * t + ph)).sin(),
            Shape::Square { duty } => {
                let pos = (f * t + ph).rem_euclid(1.0);
                if pos < duty as f64 {
                    o + a
                } else {
                    o - a
                }
            }
            Shape::Ramp => o + a * (f * t).min(1.0),
        }
    }

    #[test]
    fn constant_sine_and_ramp_match_f64() {
        let cases = [
            Waveform::constant(-12.5),
            Waveform::sine(20.0, 2.0, 0.0),
            Waveform {
                offset_mt: 3.0,
                ..Waveform::sine(10.0, 7.3, -45.0)
            },
            Waveform::sine(30.0, 0.001, 90.0),
            Waveform::ramp(0.0, 30.0, 0.75),
            Waveform::ramp(5.0, -20.0, 0.0123),
        ];
        for w in cases {
            let g = Generator::new(&w, TICK);
            let scale = (w.amplitude_mt.abs() + w.offset_mt.abs()) as f64;
            for n in (0..30_000u64).step_by(7) {
                let t = n as f64 / TICK as f64;
                let err = (g.value(n) as f64 - reference(&w, t)).abs();
                // Sine method error plus f32 rounding of the result.
                assert!(err <= scale * 2e-6, "{w:?} at {n}: {err}");
            }
        }
    }

    #[test]
    fn square_edges_land_on_the_nearest_tick() {
        // 3 Hz at 10 kHz: a period is 3333.33 ticks, so edges fall between
        // ticks at every fraction; duty 0.3 and a phase shift move them more.
        let w = Waveform {
            shape: Shape::Square { duty: 0.3 },
            ..Waveform::square(5.0, 3.0, 17.0)
        };
        let g = Generator::new(&w, TICK);
        let mut edges = 0;
        for n in 1..40_000u64 {
            let (prev, now) = (g.value(n - 1), g.value(n));
            if prev != now {
                edges += 1;
                // The exact edge time lies within half a tick of n - 1/2 ..
                // n + 1/2, i.e. n is the nearest tick: the exact wave changes
                // between t = (n - 1/2)/tick and (n + 1/2)/tick.
                let before = reference(&w, (n as f64 - 0.5) / TICK as f64);
                let after = reference(&w, (n as f64 + 0.5) / TICK as f64);
                assert_ne!(before, after, "edge at tick {n} is not the nearest one");
                assert_eq!(now as f64, after);
            }
        }
        // Four seconds of 3 Hz: 24 edges.
        assert_eq!(edges, 24);
    }

    #[test]
    fn a_square_edge_half_way_between_two_ticks_goes_to_the_later_one() {
        // 1 Hz at 8 Hz, phase 22.5 degrees (a sixteenth of a turn), duty
        // 0.5: all exact in binary. The wave falls where the cycle position
        // reaches the duty, at t = 7/16 s, half way between ticks 3 and 4.
        // Half a tick after tick 3 the position is exactly the duty, which
        // is not below it: tick 3 already shows the low level.
        let w = Waveform {
            shape: Shape::Square { duty: 0.5 },
            ..Waveform::square(1.0, 1.0, 22.5)
        };
        let g = Generator::new(&w, 8);
        let levels: std::vec::Vec<f32> = (0..8).map(|n| g.value(n)).collect();
        assert_eq!(levels, [1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0]);
        assert_eq!(reference(&w, 3.5 / 8.0), -1.0);
    }

    #[test]
    fn phase_is_exact_after_a_billion_ticks() {
        // The phase at tick n, computed exactly in integers: n f / tick_hz
        // turns, times 2^64, mod 2^64. For f = 1 Hz that is n 2^64 / 10^4.
        let g = Generator::new(&Waveform::sine(1.0, 1.0, 0.0), TICK);
        let n: u64 = 1_000_000_000;
        let exact = ((n as u128) << 64) / TICK as u128 % (1u128 << 64);
        let got = g.phase_at(n) as u128;
        // Distance on the circle of 2^64 phase steps.
        let d = got.abs_diff(exact);
        let diff = d.min((1u128 << 64) - d);
        // Only the rounding of the increment (half a step) accumulates: n/2
        // steps of 2^-64 turn, 2.7e-11 of a turn after 10^9 ticks.
        assert!(diff <= n as u128 / 2 + 1, "diff {diff}");
        // After 10^9 ticks (10^5 s) a 1 Hz sine is back at zero phase.
        assert!(g.value(n).abs() < 1e-6);
        // And 250 ticks later at its peak.
        assert!((g.value(n + 2_500) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn closed_form_equals_accumulated_phase() {
        // A plain accumulator stepped tick by tick reaches the same phase.
        let g = Generator::new(&Waveform::sine(1.0, 123.456, 33.0), TICK);
        let mut acc = g.phase_at(0);
        for n in 1..=1_000_000u64 {
            acc = acc.wrapping_add(g.increment());
            if n % 99_991 == 0 {
                assert_eq!(acc, g.phase_at(n));
            }
        }
        assert_eq!(acc, g.phase_at(1_000_000));
    }

    #[test]
    fn axes_started_together_stay_coherent() {
        let axes = [
            Waveform::sine(10.0, 2.5, 0.0),
            Waveform::sine(10.0, 2.5, 90.0),
            Waveform::square(5.0, 2.5, 0.0),
        ];
        let gens = generators(&axes, TICK);
        let quarter = 1u64 << 62;
        for n in [0u64, 1, 12_345, 1_000_000_007, 999_999_999_999] {
            // y leads x by exactly a quarter turn, at any tick.
            assert_eq!(
                gens[1].phase_at(n).wrapping_sub(gens[0].phase_at(n)),
                quarter
            );
            assert_eq!(gens[2].phase_at(n), gens[0].phase_at(n));
        }
    }

    #[test]
    fn frequency_resolution_is_finer_than_a_millihertz() {
        let a = increment(1.000, TICK);
        let b = increment(1.001, TICK);
        assert!(b > a);
        // The realised frequency is within 1e-12 Hz of the request.
        let realised = a as f64 / TWO_POW_64 * TICK as f64;
        assert!((realised - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_frequency_that_is_not_a_positive_number_does_not_advance_the_phase() {
        for f in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -1.0, 0.0, -0.0] {
            assert_eq!(increment(f, TICK), 0, "{f}");
        }
        // The tick rate itself or above saturates.
        assert_eq!(increment(TICK as f32, TICK), u64::MAX);
        assert_eq!(increment(1e30, TICK), u64::MAX);
    }

    #[test]
    fn a_generator_is_zero_only_where_every_tick_gives_zero() {
        let zero = |w: Waveform| Generator::new(&w, TICK).is_zero();
        assert!(Generator::ZERO.is_zero());
        assert!(zero(Waveform::ZERO));
        assert!(zero(Waveform::sine(0.0, 2.0, 30.0)));
        assert!(zero(Waveform::square(0.0, 2.0, 0.0)));
        assert!(zero(Waveform::ramp(0.0, 0.0, 1.0)));
        // A constant is its offset: an amplitude it does not use (an
        // unchecked waveform) leaves it zero.
        assert!(zero(Waveform {
            amplitude_mt: 3.0,
            ..Waveform::ZERO
        }));
        assert!(!zero(Waveform::constant(0.5)));
        assert!(!zero(Waveform::sine(1.0, 2.0, 0.0)));
        assert!(!zero(Waveform {
            offset_mt: -1.0,
            ..Waveform::sine(0.0, 2.0, 0.0)
        }));
        assert!(!zero(Waveform::ramp(0.0, 5.0, 1.0)));
        assert!(!zero(Waveform::ramp(5.0, 5.0, 1.0)));
    }

    #[test]
    fn garbage_never_panics() {
        for f in [f32::NAN, f32::INFINITY, -1.0, 0.0, 1e30] {
            let w = Waveform {
                frequency_hz: f,
                phase_deg: f,
                ..Waveform::sine(1.0, 1.0, 0.0)
            };
            let g = Generator::new(&w, 0);
            let _ = g.value(u64::MAX);
            let r = Generator::new(
                &Waveform {
                    shape: Shape::Ramp,
                    ..w
                },
                1,
            );
            let _ = r.value(u64::MAX);
        }
    }
}
