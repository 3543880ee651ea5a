//! Device-side limits: the checks a request must pass, and the limiter that
//! every setpoint goes through on every tick.
//!
//! A request is checked whole before anything changes ([`check_axes`],
//! [`check_segment`]); the runtime [`Limiter`] then enforces the same limits
//! again on the actual setpoints (clamping is defence in depth: a checked
//! request never needs it) and shapes every step, including square-wave
//! edges and transitions between segments, to the slew limit.

use helmsman_protocol::{Axis, NackReason, Segment, Waveform};

use crate::clip::clip;
use crate::config::Config;

/// Checks three waveforms against the device's limits: per axis the
/// protocol's value checks and the peak against `config.limits_mt`
/// ([`Waveform::check_against`]), then the slope against the slew limit,
/// then the bound on |B| (the root sum of the axes' peaks) against the
/// magnitude limit. The first refusal wins.
pub fn check_axes(config: &Config, axes: &[Waveform; 3]) -> Result<(), NackReason> {
    for axis in Axis::ALL {
        let w = axis.of(axes);
        w.check_against(axis, *axis.of(&config.limits_mt))?;
        if let Some(slope) = w.max_slope_mt_per_s() {
            let limit = *axis.of(&config.slew_mt_per_s);
            if slope > limit {
                return Err(NackReason::SlewExceeded {
                    axis,
                    requested_mt_per_s: slope,
                    limit_mt_per_s: limit,
                });
            }
        }
    }
    if let Some(limit) = config.magnitude_limit_mt {
        let p = [axes[0].peak_mt(), axes[1].peak_mt(), axes[2].peak_mt()];
        let bound = libm::sqrtf(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        if bound > limit {
            return Err(NackReason::MagnitudeExceeded {
                requested_mt: bound,
                limit_mt: limit,
            });
        }
    }
    Ok(())
}

/// Checks a program segment: the protocol's [`Segment::check`] (duration,
/// repeat count, hard limits), then [`check_axes`] with the device's limits.
pub fn check_segment(config: &Config, segment: &Segment) -> Result<(), NackReason> {
    segment.check()?;
    check_axes(config, &segment.axes)
}

/// The runtime limiter: holds the field setpoint and moves it toward each
/// tick's target no faster than the slew limit, inside the peak and
/// magnitude limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limiter {
    setpoint: [f32; 3],
    limits: [f32; 3],
    step: [f32; 3],
    magnitude: Option<f32>,
}

impl Limiter {
    /// A limiter at zero for `config` (which should be sanitized).
    pub fn new(config: &Config) -> Limiter {
        let dt = config.dt();
        Limiter {
            setpoint: [0.0; 3],
            limits: config.limits_mt,
            step: [
                config.slew_mt_per_s[0] * dt,
                config.slew_mt_per_s[1] * dt,
                config.slew_mt_per_s[2] * dt,
            ],
            magnitude: config.magnitude_limit_mt,
        }
    }

    /// The current setpoint, mT.
    pub fn setpoint(&self) -> [f32; 3] {
        self.setpoint
    }

    /// Whether every axis is at exactly zero.
    #[inline]
    pub fn is_zero(&self) -> bool {
        self.setpoint == [0.0; 3]
    }

    /// Sets zero at once, without slewing: for emergency stop and faults.
    #[inline]
    pub fn zero(&mut self) {
        self.setpoint = [0.0; 3];
    }

    /// Moves the setpoint one tick toward `target` and returns it.
    ///
    /// The target is first clamped to the peak limits and scaled into the
    /// magnitude limit (a non-finite target counts as zero). Each axis then
    /// moves by at most its slew step. If the moved point would leave the
    /// magnitude limit (axes moving at different rates can bulge outward),
    /// only the axes whose magnitude shrinks move this tick, unless the
    /// moved point is the (scaled) target itself; since the setpoint
    /// starts inside the limit, it never leaves it.
    #[inline]
    pub fn step(&mut self, target: [f32; 3]) -> [f32; 3] {
        let mut t = [0f32; 3];
        for ((t, v), &limit) in t.iter_mut().zip(target).zip(&self.limits) {
            *t = clip(if v.is_finite() { v } else { 0.0 }, limit);
        }
        if let Some(m) = self.magnitude {
            let norm = libm::sqrtf(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
            // `m` is finite and at least zero (sanitized), so `norm` is
            // positive here.
            if norm > m {
                let k = m / norm;
                for v in t.iter_mut() {
                    *v *= k;
                }
            }
        }
        let mut next = self.setpoint;
        for (((n, &s), t), &step) in next.iter_mut().zip(&self.setpoint).zip(t).zip(&self.step) {
            let e = t - s;
            // Land exactly on the target when within one step, so a ramp
            // down ends at exactly zero.
            *n = if e.abs() <= step {
                t
            } else {
                s + step.copysign(e)
            };
        }
        if let Some(m) = self.magnitude {
            let norm2 = next[0] * next[0] + next[1] * next[1] + next[2] * next[2];
            // The target itself is inside the limit (scaled onto it above),
            // though its square may pass m² by a rounding: it is never held
            // back.
            if norm2 > m * m && next != t {
                for (n, s) in next.iter_mut().zip(self.setpoint) {
                    if n.abs() > s.abs() {
                        *n = s;
                    }
                }
            }
        }
        self.setpoint = next;
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::{Field, Shape};

    fn config() -> Config {
        Config::default()
    }

    #[test]
    fn peak_limits_are_the_rigs_and_refusals_are_typed() {
        let c = config();
        assert!(check_axes(
            &c,
            &[
                Waveform::constant(30.0),
                Waveform::constant(25.0),
                Waveform::constant(-15.0)
            ]
        )
        .is_ok());
        assert_eq!(
            check_axes(
                &c,
                &[Waveform::ZERO, Waveform::constant(25.5), Waveform::ZERO]
            ),
            Err(NackReason::LimitExceeded {
                axis: Axis::Y,
                requested_mt: 25.5,
                limit_mt: 25.0
            })
        );
        // A configured limit below the rig's is the one enforced.
        let lower = Config {
            limits_mt: [10.0, 25.0, 15.0],
            ..c
        };
        assert!(matches!(
            check_axes(
                &lower,
                &[Waveform::constant(12.0), Waveform::ZERO, Waveform::ZERO]
            ),
            Err(NackReason::LimitExceeded {
                axis: Axis::X,
                limit_mt: 10.0,
                ..
            })
        ));
        // A configured limit above the rig's is lowered by sanitizing.
        let higher = Config {
            limits_mt: [50.0, 25.0, 15.0],
            ..c
        }
        .sanitized();
        assert_eq!(higher.limits_mt[0], 30.0);
        // A negative, infinite or NaN limit is no limit to trust: zero.
        let nonsense = Config {
            limits_mt: [-5.0, f32::INFINITY, f32::NAN],
            ..c
        }
        .sanitized();
        assert_eq!(nonsense.limits_mt, [0.0; 3]);
        assert_eq!(
            check_axes(
                &nonsense,
                &[Waveform::constant(0.5), Waveform::ZERO, Waveform::ZERO]
            ),
            Err(NackReason::LimitExceeded {
                axis: Axis::X,
                requested_mt: 0.5,
                limit_mt: 0.0
            })
        );
    }

    #[test]
    fn slopes_above_the_slew_limit_are_refused() {
        let c = config();
        // 10 mT at 10 Hz: 628 mT/s > 500.
        let r = check_axes(
            &c,
            &[
                Waveform::sine(10.0, 10.0, 0.0),
                Waveform::ZERO,
                Waveform::ZERO,
            ],
        );
        assert!(
            matches!(r, Err(NackReason::SlewExceeded { axis: Axis::X, limit_mt_per_s, .. }) if limit_mt_per_s == 500.0)
        );
        // A ramp of 30 mT in 0.75 s is 40 mT/s.
        assert!(check_axes(
            &c,
            &[
                Waveform::ZERO,
                Waveform::ZERO,
                Waveform::ramp(0.0, 15.0, 0.75)
            ]
        )
        .is_ok());
        // Square waves are shaped, not refused.
        assert!(check_axes(
            &c,
            &[
                Waveform::square(20.0, 100.0, 0.0),
                Waveform::ZERO,
                Waveform::ZERO
            ]
        )
        .is_ok());
    }

    #[test]
    fn magnitude_limit_is_optional_and_checked_last() {
        let axes = [
            Waveform::constant(20.0),
            Waveform::constant(20.0),
            Waveform::ZERO,
        ];
        assert!(check_axes(&config(), &axes).is_ok());
        let c = Config {
            magnitude_limit_mt: Some(25.0),
            ..config()
        };
        assert!(
            matches!(check_axes(&c, &axes), Err(NackReason::MagnitudeExceeded { limit_mt, .. }) if limit_mt == 25.0)
        );
    }

    #[test]
    fn bad_values_are_refused_before_limits() {
        let mut w = Waveform::square(1.0, 2.0, 0.0);
        w.shape = Shape::Square { duty: 0.0 };
        assert_eq!(
            check_axes(&config(), &[Waveform::ZERO, Waveform::ZERO, w]),
            Err(NackReason::InvalidValue {
                field: Field::Duty,
                axis: Some(Axis::Z)
            })
        );
        let s = Segment {
            duration_us: 0,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        assert!(matches!(
            check_segment(&config(), &s),
            Err(NackReason::InvalidValue {
                field: Field::Duration,
                ..
            })
        ));
    }

    #[test]
    fn steps_never_exceed_the_slew_limit() {
        let c = config();
        let mut l = Limiter::new(&c);
        let max_step = 500.0 / 10_000.0;
        let targets = [
            [30.0, -25.0, 15.0],
            [-30.0, 25.0, -15.0],
            [0.0; 3],
            [f32::NAN, 1e9, -1e9],
        ];
        let mut prev = l.setpoint();
        for t in targets {
            for _ in 0..2_000 {
                let s = l.step(t);
                for i in 0..3 {
                    assert!((s[i] - prev[i]).abs() <= max_step * 1.0001);
                    assert!(s[i].abs() <= c.limits_mt[i]);
                }
                prev = s;
            }
        }
        // The last target was clamped: NaN to 0, huge values to the limits.
        assert_eq!(l.setpoint(), [0.0, 25.0, -15.0]);
    }

    #[test]
    fn reaches_the_target_exactly() {
        let mut l = Limiter::new(&config());
        for _ in 0..1000 {
            l.step([1.234, 0.0, 0.0]);
        }
        assert_eq!(l.setpoint(), [1.234, 0.0, 0.0]);
        for _ in 0..1000 {
            l.step([0.0; 3]);
        }
        assert!(l.is_zero());
    }

    #[test]
    fn magnitude_is_never_exceeded_on_the_way() {
        let c = Config {
            magnitude_limit_mt: Some(20.0),
            slew_mt_per_s: [100.0, 500.0, 500.0],
            ..config()
        };
        let mut l = Limiter::new(&c);
        for t in [
            [20.0, 0.0, 0.0],
            [0.0, 20.0, 0.0],
            [0.0, 0.0, 15.0],
            [30.0, 25.0, 15.0],
        ] {
            for _ in 0..5_000 {
                let s = l.step(t);
                let n = libm::sqrtf(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
                assert!(n <= 20.0 * 1.000_01, "{s:?}");
            }
        }
    }

    fn norm(s: [f32; 3]) -> f32 {
        libm::sqrtf(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    }

    #[test]
    fn a_slope_at_the_slew_limit_is_accepted_and_one_above_refused() {
        let c = config();
        // A ramp's slope is frequency times amplitude: 50 Hz x 10 mT is
        // exactly the 500 mT/s limit.
        let ramp = |f: f32| Waveform {
            frequency_hz: f,
            ..Waveform::ramp(0.0, 10.0, 1.0)
        };
        for axis in Axis::ALL {
            let mut axes = [Waveform::ZERO; 3];
            axes[axis.index()] = ramp(50.0);
            assert_eq!(check_axes(&c, &axes), Ok(()), "{axis}");
            axes[axis.index()] = ramp(50.01);
            assert!(
                matches!(check_axes(&c, &axes), Err(NackReason::SlewExceeded { axis: a, .. }) if a == axis),
                "{axis}"
            );
        }
    }

    #[test]
    fn the_magnitude_check_on_requests_takes_every_axis() {
        let c = Config {
            magnitude_limit_mt: Some(20.0),
            ..config()
        };
        let k = Waveform::constant;
        // At the limit exactly (12² + 16² = 20²), on every pair of axes.
        for axes in [
            [k(12.0), k(16.0), Waveform::ZERO],
            [k(16.0), Waveform::ZERO, k(-12.0)],
            [Waveform::ZERO, k(-16.0), k(12.0)],
        ] {
            assert_eq!(check_axes(&c, &axes), Ok(()), "{axes:?}");
        }
        // Past it, on one axis alone and on each pair.
        for (axes, bound) in [
            ([k(25.0), Waveform::ZERO, Waveform::ZERO], 25.0),
            ([Waveform::ZERO, k(20.5), Waveform::ZERO], 20.5),
            ([k(16.0), Waveform::ZERO, k(-12.1)], 20.06),
            ([Waveform::ZERO, k(16.0), k(12.1)], 20.06),
            ([k(-12.1), k(16.0), Waveform::ZERO], 20.07),
        ] {
            match check_axes(&c, &axes) {
                Err(NackReason::MagnitudeExceeded {
                    requested_mt,
                    limit_mt,
                }) => {
                    assert_eq!(limit_mt, 20.0);
                    assert!(
                        (requested_mt - bound).abs() < 0.01,
                        "{axes:?}: {requested_mt}"
                    );
                }
                other => panic!("{axes:?}: {other:?}"),
            }
        }
        // The bound is taken over the peaks: a sine's offset plus amplitude.
        let sine = Waveform::sine(8.0, 1.0, 0.0);
        let axes = [
            Waveform {
                offset_mt: 8.0,
                ..sine
            },
            k(12.5),
            Waveform::ZERO,
        ];
        assert!(matches!(
            check_axes(&c, &axes),
            Err(NackReason::MagnitudeExceeded { .. })
        ));
    }

    #[test]
    fn a_target_past_the_magnitude_limit_is_scaled_onto_it_in_its_direction() {
        let c = Config {
            magnitude_limit_mt: Some(10.0),
            ..config()
        };
        for target in [
            [0.0, 0.0, 15.0],
            [0.0, -20.0, 0.0],
            [30.0, 0.0, 0.0],
            [12.0, -9.0, 8.0],
            [-30.0, 25.0, -15.0],
        ] {
            let mut l = Limiter::new(&c);
            for _ in 0..2_000 {
                l.step(target);
            }
            let s = l.setpoint();
            let k = 10.0 / norm(target);
            for i in 0..3 {
                assert!((s[i] - target[i] * k).abs() < 1e-4, "{target:?}: {s:?}");
            }
            // It stays there.
            assert_eq!(l.step(target), s);
        }
        // Inside the limit a target is not scaled.
        let mut l = Limiter::new(&c);
        for _ in 0..2_000 {
            l.step([6.0, -8.0, 0.0]);
        }
        assert_eq!(l.setpoint(), [6.0, -8.0, 0.0]);
    }

    #[test]
    fn the_magnitude_holds_between_two_targets_whatever_axis_lags() {
        // From one axis at the limit to another, the slow axis moving at a
        // fifth of the speed of the fast one: moving each axis by its own
        // step would bulge out to sqrt(2) times the limit.
        for slow in 0..3 {
            let mut slew = [500.0; 3];
            slew[slow] = 100.0;
            let c = Config {
                magnitude_limit_mt: Some(15.0),
                slew_mt_per_s: slew,
                ..config()
            };
            for fast in (0..3).filter(|&f| f != slow) {
                let mut from = [0.0; 3];
                from[slow] = 15.0;
                let mut to = [0.0; 3];
                to[fast] = 15.0;
                let mut l = Limiter::new(&c);
                for _ in 0..5_000 {
                    l.step(from);
                }
                assert_eq!(l.setpoint(), from);
                let mut worst = 0f32;
                for _ in 0..5_000 {
                    worst = worst.max(norm(l.step(to)));
                }
                assert!(worst <= 15.0 * 1.000_01, "slow {slow} fast {fast}: {worst}");
                assert_eq!(l.setpoint(), to, "slow {slow} fast {fast}");
            }
        }
    }

    #[test]
    fn each_axis_moves_by_exactly_its_step_toward_the_target() {
        let c = Config {
            slew_mt_per_s: [100.0, 200.0, 300.0],
            ..config()
        };
        let mut l = Limiter::new(&c);
        let s = l.step([10.0, -10.0, 10.0]);
        let expect = [0.01, -0.02, 0.03];
        for i in 0..3 {
            assert!((s[i] - expect[i]).abs() < 1e-7, "{s:?}");
        }
        // Within one step of the target it lands on it exactly.
        let mut l = Limiter::new(&c);
        assert_eq!(l.step([0.01, -0.02, 0.03]), [0.01, -0.02, 0.03]);
        assert_eq!(l.step([0.0; 3]), [0.0; 3]);
    }

    /// A limiter at 1024 Hz, where the slew steps below are exact binary
    /// fractions, with a 5 mT magnitude limit.
    fn exact(slew: [f32; 3]) -> Limiter {
        Limiter::new(&Config {
            tick_hz: 1024,
            slew_mt_per_s: slew,
            magnitude_limit_mt: Some(5.0),
            ..config()
        })
    }

    /// Steps toward `target` until it is reached.
    fn settle(l: &mut Limiter, target: [f32; 3]) {
        for _ in 0..1_000 {
            l.step(target);
        }
        assert_eq!(l.setpoint(), target);
    }

    #[test]
    fn a_point_on_the_magnitude_limit_is_inside_it() {
        // Steps of 0.125 mT: from (3.125, 3.875, 0) toward (0, 5, 0) the
        // next point is (3, 4, 0), exactly on the 5 mT sphere. It is taken.
        let mut l = exact([128.0; 3]);
        settle(&mut l, [3.125, 3.875, 0.0]);
        assert_eq!(l.step([0.0, 5.0, 0.0]), [3.0, 4.0, 0.0]);
    }

    #[test]
    fn an_axis_crossing_zero_keeps_moving_when_the_others_are_held() {
        // Steps of 0.125, 0.0625 and 0.25 mT. From (0.0625, 4, 2.875)
        // toward (-0.0625, 0, 4): x crosses zero to -0.0625, y shrinks,
        // z would grow past the 5 mT sphere and is held. x's magnitude does
        // not grow, so x moves.
        let mut l = exact([128.0, 64.0, 256.0]);
        settle(&mut l, [0.0625, 4.0, 2.875]);
        assert_eq!(l.step([-0.0625, 0.0, 4.0]), [-0.0625, 3.9375, 2.875]);
    }

    #[test]
    fn a_zero_magnitude_limit_holds_exactly_zero() {
        let mut l = Limiter::new(&Config {
            magnitude_limit_mt: Some(0.0),
            ..config()
        });
        for target in [[0.0; 3], [5.0, -3.0, 1.0], [0.0, 0.0, -15.0]] {
            for _ in 0..10 {
                assert_eq!(l.step(target), [0.0; 3], "{target:?}");
            }
        }
    }

    /// Ramps `config`'s x axis from zero to `to` and back, checking every
    /// tick's move against the step and the rounding of its `f32` sum
    /// (half a unit in the last place of `to`); the ticks each way.
    fn ramp(config: &Config, to: f32) -> (u64, u64) {
        let c = config.sanitized();
        let step = f64::from(c.slew_mt_per_s[0] * c.dt());
        let most = step + 0.5 * f64::from(crate::config::ulp(to));
        let mut l = Limiter::new(&c);
        let mut legs = [0u64; 2];
        for (leg, target) in legs.iter_mut().zip([to, 0.0]) {
            let mut s = l.setpoint()[0];
            while s != target {
                let n = l.step([target, 0.0, 0.0])[0];
                // In f64, where the difference of two f32 is exact.
                let moved = (f64::from(n) - f64::from(s)).abs();
                assert!(moved <= most, "{s} -> {n}: {moved} > {most}");
                assert!(moved > 0.0, "stalled at {s} toward {target}");
                s = n;
                *leg += 1;
                assert!(*leg < 10_000_000, "no end toward {target}");
            }
        }
        (legs[0], legs[1])
    }

    #[test]
    fn no_tick_moves_past_the_step_and_its_rounding_and_the_ramp_down_bound_holds() {
        // Steps from 5e-5 to 0.5 mT: where a step is a few thousand units
        // in the last place of 30 mT or fewer, the f32 sums' rounding is a
        // large part of it. Before, such a ramp down from 30 mT took up to
        // 0.4 % more ticks than the bound allowed.
        for tick_hz in [1_000, 10_000, 20_000, 48_000] {
            for slew in [2.5, 10.0, 25.0, 125.0, 500.0] {
                let c = Config {
                    tick_hz,
                    slew_mt_per_s: [slew; 3],
                    ..config()
                };
                let (_, down) = ramp(&c, 30.0);
                let bound = c.sanitized().ramp_down_ticks();
                assert!(down <= bound, "{tick_hz} Hz, {slew} mT/s: {down} > {bound}");
            }
        }
    }

    #[test]
    fn a_slew_too_small_for_the_f32_setpoint_is_raised_to_one_that_moves() {
        // 1e-6 mT/s at 10 kHz is a step of 1e-10 mT, lost to rounding long
        // before 30 mT (a unit in the last place there is 1.9e-6 mT): the
        // ramp would stall.
        let c = Config {
            slew_mt_per_s: [1e-6; 3],
            ..config()
        };
        let s = c.sanitized();
        let least = crate::config::MIN_STEP_ULPS * crate::config::ulp(30.0) * 10_000.0;
        assert_eq!(s.slew_mt_per_s[0], least);
        assert!(s.slew_mt_per_s[0] < 1.5, "{}", s.slew_mt_per_s[0]);
        // A slew that moves is kept as it is.
        assert_eq!(config().sanitized().slew_mt_per_s, [500.0; 3]);
        let (up, down) = ramp(&c, 30.0);
        assert!(down <= s.ramp_down_ticks(), "{down}");
        assert!(up > 100_000, "{up}");
    }
}
