//! Field to current, and the current loop of one R-L coil.
//!
//! The loop is a PI controller tuned to cancel the coil's pole,
//! `kp = L / (tr ln 9)`, `ki = R / (tr ln 9)`, so that on its own it gives
//! `I / I* = 1 / (1 + s tr / ln 9)`: first order, 10-90 % rise time `tr`, no
//! overshoot. Feed-forward `V = R I* + L dI*/dt` (the derivative from
//! successive setpoints, which the slew limiter keeps bounded) supplies
//! nearly all the voltage when the coil model is right, leaving the PI to
//! correct model error. When the output saturates at the driver's voltage,
//! the integrator is frozen unless its error would pull the output back out
//! of saturation (conditional integration): no wind-up, no overshoot on
//! recovery.

use crate::clip::clip;
use crate::config::CoilParams;

/// `ln 9`: the 10-90 % rise time of a first-order lag is `tau ln 9`.
const LN_9: f32 = 2.197_224_6;

/// PI gains of the pole-cancelling design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Proportional gain, V/A.
    pub kp: f32,
    /// Integral gain, V/(A s).
    pub ki: f32,
}

impl Gains {
    /// `kp = L/(tr ln 9)`, `ki = R/(tr ln 9)` for rise time `rise_time_s`.
    pub fn for_coil(coil: &CoilParams, rise_time_s: f32) -> Gains {
        let tau = rise_time_s / LN_9;
        Gains {
            kp: coil.l_h / tau,
            ki: coil.r_ohm / tau,
        }
    }
}

/// The current loop of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentLoop {
    gains: Gains,
    r_ohm: f32,
    v_max: f32,
    /// `L / dt` and `ki dt`, taken once: the tick has no division.
    l_per_dt: f32,
    ki_dt: f32,
    feed_forward: bool,
    integral: f32,
    prev_ref: f32,
    saturated: bool,
}

impl CurrentLoop {
    /// A loop for `coil` at control period `dt` s with target rise time
    /// `rise_time_s`, feed-forward on. Parameters should be sanitized
    /// (positive and finite).
    pub fn new(coil: &CoilParams, rise_time_s: f32, dt: f32) -> CurrentLoop {
        let gains = Gains::for_coil(coil, rise_time_s);
        CurrentLoop {
            gains,
            r_ohm: coil.r_ohm,
            v_max: coil.v_max,
            l_per_dt: coil.l_h / dt,
            ki_dt: gains.ki * dt,
            feed_forward: true,
            integral: 0.0,
            prev_ref: 0.0,
            saturated: false,
        }
    }

    /// The same loop with feed-forward on or off (off: the PI alone, the
    /// textbook first-order response).
    pub fn with_feed_forward(mut self, on: bool) -> CurrentLoop {
        self.feed_forward = on;
        self
    }

    /// The gains in use.
    pub fn gains(&self) -> Gains {
        self.gains
    }

    /// Whether the last output was clipped at the driver's voltage.
    pub fn saturated(&self) -> bool {
        self.saturated
    }

    /// Forgets the integrator and the last setpoint.
    #[inline]
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.prev_ref = 0.0;
        self.saturated = false;
    }

    /// Feed-forward voltage for setpoint `i_ref` (and the previous one).
    fn feed_forward(&self, i_ref: f32) -> f32 {
        if !self.feed_forward {
            return 0.0;
        }
        self.r_ohm * i_ref + self.l_per_dt * (i_ref - self.prev_ref)
    }

    /// The current (A) the coil is due at on the tick whose setpoint is
    /// `i_ref`: with feed-forward the last setpoint, which the feed-forward
    /// of its tick brings the coil to by this one; for the PI alone, `i_ref`
    /// itself.
    #[inline]
    pub fn due(&self, i_ref: f32) -> f32 {
        if self.feed_forward {
            self.prev_ref
        } else {
            i_ref
        }
    }

    /// One tick: the voltage to apply for current setpoint `i_ref` A given
    /// the measured current `measured` A, clipped to `±v_max`.
    #[inline]
    pub fn step(&mut self, i_ref: f32, measured: f32) -> f32 {
        // The error is taken against the current due now ([`Self::due`]).
        // Against `i_ref`, the error of a ramp would be one tick's step,
        // which the integrator would build into a lead that carries the
        // current a step past the setpoint where the ramp stops (past the
        // field limit at a full-scale plateau).
        let error = self.due(i_ref) - measured;
        let ff = self.feed_forward(i_ref);
        self.prev_ref = i_ref;
        let unclipped = ff + self.gains.kp * error + self.integral;
        let (above, below) = (unclipped > self.v_max, unclipped < -self.v_max);
        let v = clip(unclipped, self.v_max);
        self.saturated = v != unclipped;
        // Integrate unless saturated with an error that pushes further out.
        let pushes_out = (above && error > 0.0) || (below && error < 0.0);
        if !pushes_out {
            // The integrator alone never needs more than the driver has.
            self.integral = clip(self.integral + self.ki_dt * error, self.v_max);
        }
        if v.is_finite() {
            v
        } else {
            self.reset();
            0.0
        }
    }

    /// Feed-forward only, for a device without current sensing.
    #[inline]
    pub fn open_loop(&mut self, i_ref: f32) -> f32 {
        let ff = self.feed_forward(i_ref);
        self.prev_ref = i_ref;
        let v = clip(ff, self.v_max);
        self.saturated = v != ff;
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 1e-4;

    /// The discrete R-L plant, exact for a voltage held over each tick:
    /// `I' = I e^(-dt R/L) + V/R (1 - e^(-dt R/L))`.
    struct Plant {
        r: f64,
        l: f64,
        i: f64,
    }

    impl Plant {
        fn step(&mut self, v: f32) -> f32 {
            let a = (-(DT as f64) * self.r / self.l).exp();
            self.i = self.i * a + v as f64 / self.r * (1.0 - a);
            self.i as f32
        }
    }

    fn reference_plant() -> Plant {
        Plant {
            r: 2.4,
            l: 0.033,
            i: 0.0,
        }
    }

    /// Runs a step of `target` A for `ticks` ticks and returns the currents.
    fn run(
        lp: &mut CurrentLoop,
        plant: &mut Plant,
        target: f32,
        ticks: usize,
    ) -> std::vec::Vec<f32> {
        let mut out = std::vec::Vec::new();
        let mut i = plant.i as f32;
        for _ in 0..ticks {
            let v = lp.step(target, i);
            i = plant.step(v);
            out.push(i);
        }
        out
    }

    extern crate std;

    fn rise_time(samples: &[f32], from: f32, to: f32) -> f32 {
        let at = |frac: f32| {
            samples
                .iter()
                .position(|&i| (i - from) / (to - from) >= frac)
                .unwrap_or(samples.len()) as f32
                * DT
        };
        at(0.9) - at(0.1)
    }

    #[test]
    fn pi_alone_has_the_designed_rise_time_and_no_overshoot() {
        let coil = CoilParams::REFERENCE;
        for tr in [0.002f32, 0.005, 0.01] {
            let mut lp = CurrentLoop::new(&coil, tr, DT).with_feed_forward(false);
            let mut plant = reference_plant();
            // 1 A: kp * 1 A stays inside 48 V, so the loop stays linear.
            let i = run(&mut lp, &mut plant, 1.0, 2_000);
            let measured = rise_time(&i, 0.0, 1.0);
            assert!(
                (measured - tr).abs() <= 0.05 * tr + DT,
                "tr {tr}: {measured}"
            );
            let peak = i.iter().cloned().fold(0.0, f32::max);
            assert!(peak <= 1.0 + 1e-3, "overshoot {peak}");
            assert!((i[1_999] - 1.0).abs() < 1e-3);
        }
    }

    #[test]
    fn feed_forward_tracks_a_slewed_ramp_closely() {
        // 250 A/s (500 mT/s at 2 mT/A) up to 15 A: the slew-limited setpoints.
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        let mut plant = reference_plant();
        let mut i = 0.0;
        let mut worst = 0f32;
        for n in 0..1_000 {
            let target = (n as f32 * DT * 250.0).min(15.0);
            let v = lp.step(target, i);
            assert!(!lp.saturated());
            i = plant.step(v);
            worst = worst.max((target - i).abs());
        }
        // Without feed-forward the lag would be 250 A/s * 2.3 ms = 0.57 A.
        assert!(worst < 0.05, "{worst}");
    }

    #[test]
    fn feed_forward_stops_where_a_slewed_ramp_stops() {
        // The same ramp, held at 15 A (the x axis' 30 mT at 2 mT/A): with
        // the coil model right, the current never passes the setpoint. It
        // once went one tick's step (0.025 A) past it, the error having
        // been taken against the setpoint the coil reaches a tick later.
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        let mut plant = reference_plant();
        let (mut i, mut peak) = (0f32, 0f32);
        for n in 0..3_000 {
            let target = (n as f32 * DT * 250.0).min(15.0);
            let v = lp.step(target, i);
            i = plant.step(v);
            peak = peak.max(i);
        }
        assert!(peak <= 15.0 + 1e-4, "{peak}");
        assert!((i - 15.0).abs() < 1e-4, "{i}");
    }

    #[test]
    fn saturated_step_recovers_without_overshoot() {
        // 15 A step: the PI wants kp * 15 A = 1000 V, far above 48 V.
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT).with_feed_forward(false);
        let mut plant = reference_plant();
        let i = run(&mut lp, &mut plant, 15.0, 5_000);
        let peak = i.iter().cloned().fold(0.0, f32::max);
        assert!(peak < 15.0 * 1.01, "overshoot to {peak}");
        assert!((i[4_999] - 15.0).abs() < 1e-2);
        // Voltage-limited: at least as slow as the plant driven at 48 V.
        let t90 = i.iter().position(|&x| x >= 13.5).unwrap() as f32 * DT;
        let limit = -(0.033 / 2.4) * (1.0 - 13.5 * 2.4 / 48.0f32).ln();
        assert!(t90 >= limit * 0.99, "{t90} < {limit}");
    }

    #[test]
    fn without_anti_windup_the_same_step_would_overshoot() {
        // The counterfactual, to show the test above can fail: a PI that
        // integrates through saturation.
        let coil = CoilParams::REFERENCE;
        let g = Gains::for_coil(&coil, 0.005);
        let mut plant = reference_plant();
        let (mut integral, mut i, mut peak) = (0f32, 0f32, 0f32);
        for _ in 0..5_000 {
            let e = 15.0 - i;
            let v = (g.kp * e + integral).clamp(-48.0, 48.0);
            integral += g.ki * e * DT;
            i = plant.step(v);
            peak = peak.max(i);
        }
        assert!(peak > 15.0 * 1.01, "{peak}");
    }

    #[test]
    fn integral_removes_model_error() {
        // The plant's resistance is 25 % above the model's.
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        let mut plant = Plant {
            r: 3.0,
            l: 0.033,
            i: 0.0,
        };
        let i = run(&mut lp, &mut plant, 5.0, 10_000);
        assert!((i[9_999] - 5.0).abs() < 1e-3);
    }

    #[test]
    fn non_finite_measurement_gives_zero_volts() {
        let mut lp = CurrentLoop::new(&CoilParams::REFERENCE, 0.005, DT);
        assert_eq!(lp.step(1.0, f32::NAN), 0.0);
        assert!(lp.step(1.0, 0.0).is_finite());
    }

    #[test]
    fn saturated_negative_step_recovers_without_undershoot() {
        // The mirror of the positive step: -15 A, the PI at the -48 V rail.
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT).with_feed_forward(false);
        let mut plant = reference_plant();
        let mut i = 0f32;
        let mut low = 0f32;
        let mut saturated_ticks = 0;
        for n in 0..5_000 {
            let v = lp.step(-15.0, i);
            assert!((-48.0..=48.0).contains(&v));
            if lp.saturated() {
                assert_eq!(v, -48.0, "tick {n}");
                saturated_ticks += 1;
            }
            i = plant.step(v);
            low = low.min(i);
        }
        assert!(low > -15.0 * 1.01, "undershoot to {low}");
        assert!((i + 15.0).abs() < 1e-2, "{i}");
        assert!(saturated_ticks > 10, "{saturated_ticks}");
        assert!(!lp.saturated());
    }

    #[test]
    fn the_first_output_is_feed_forward_plus_proportional() {
        let coil = CoilParams::REFERENCE;
        let g = Gains::for_coil(&coil, 0.005);
        // kp = L ln 9 / tr, ki = R ln 9 / tr.
        assert!((g.kp - 0.033 * LN_9 / 0.005).abs() < 1e-3, "{g:?}");
        assert!((g.ki - 2.4 * LN_9 / 0.005).abs() < 1e-2, "{g:?}");
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        assert_eq!(lp.gains(), g);
        // 0.1 A asked, 0.05 A measured, nothing asked before: R I* + L/dt
        // (I* - 0) + kp (0 - 0.05), the error against the current due now.
        let v = lp.step(0.1, 0.05);
        let expect = 2.4 * 0.1 + 0.033 / DT * 0.1 - g.kp * 0.05;
        assert!((v - expect).abs() < 1e-3, "{v} vs {expect}");
        assert!(!lp.saturated());
        // Without feed-forward, the PI alone.
        let mut pi = CurrentLoop::new(&coil, 0.005, DT).with_feed_forward(false);
        let v = pi.step(0.1, 0.05);
        assert!((v - g.kp * 0.05).abs() < 1e-5, "{v}");
        // The next tick adds the integral of the first error.
        let v = pi.step(0.1, 0.05);
        assert!((v - g.kp * 0.05 - g.ki * DT * 0.05).abs() < 1e-5, "{v}");
    }

    #[test]
    fn reset_forgets_the_integrator_and_the_last_setpoint() {
        let coil = CoilParams::REFERENCE;
        let fresh = CurrentLoop::new(&coil, 0.005, DT);
        let mut lp = fresh;
        // A coil that never answers: the integrator winds to its clip
        // and the output sits at the rail.
        for _ in 0..2_000 {
            lp.step(10.0, 0.0);
        }
        assert!(lp.saturated());
        assert_ne!(lp, fresh);
        lp.reset();
        assert!(!lp.saturated());
        // Zero asked and measured: a fresh loop gives exactly zero.
        assert_eq!(lp.step(0.0, 0.0), 0.0);
        let mut lp2 = fresh;
        for _ in 0..2_000 {
            lp2.step(-10.0, 0.0);
        }
        lp2.reset();
        let mut f = fresh;
        assert_eq!(lp2.step(0.5, 0.2), f.step(0.5, 0.2));
    }

    #[test]
    fn open_loop_applies_the_coil_model_alone() {
        let coil = CoilParams::REFERENCE;
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        // A step of 0.1 A: R I + L dI/dt.
        let v = lp.open_loop(0.1);
        assert!((v - (2.4 * 0.1 + 0.033 / DT * 0.1)).abs() < 1e-3, "{v}");
        assert!(!lp.saturated());
        // Held: R I.
        assert!((lp.open_loop(0.1) - 0.24).abs() < 1e-5);
        assert!((lp.open_loop(-5.0) + 48.0).abs() < 1e-5);
        assert!(lp.saturated());
        assert!((lp.open_loop(-5.0) + 12.0).abs() < 1e-4);
        assert!(!lp.saturated());
        // A reading plays no part: the plant follows the model.
        let mut plant = reference_plant();
        let mut lp = CurrentLoop::new(&coil, 0.005, DT);
        let mut i = 0.0;
        for n in 0..2_000 {
            let target = (n as f32 * DT * 250.0).min(10.0);
            i = plant.step(lp.open_loop(target));
        }
        assert!((i - 10.0).abs() < 0.05, "{i}");
        assert_eq!(lp.open_loop(f32::NAN), 0.0);
    }

    #[test]
    fn an_output_exactly_at_the_rail_is_not_saturated() {
        // A driver whose rail is exactly kp x 1 A: a 1 A error from rest,
        // without feed-forward, asks for exactly the rail. That is not past
        // it, so the error is integrated.
        let tr = 0.005;
        let kp = Gains::for_coil(&CoilParams::REFERENCE, tr).kp;
        let coil = CoilParams {
            v_max: kp,
            ..CoilParams::REFERENCE
        };
        let mut lp = CurrentLoop::new(&coil, tr, DT).with_feed_forward(false);
        assert_eq!(lp.step(1.0, 0.0), kp);
        assert!(!lp.saturated());
        // No error now: the output is the integral of the first one.
        let ki_dt = lp.gains().ki * DT;
        assert_eq!(lp.step(0.0, 0.0), ki_dt);
        // The same at the negative rail.
        let mut lp = CurrentLoop::new(&coil, tr, DT).with_feed_forward(false);
        assert_eq!(lp.step(-1.0, 0.0), -kp);
        assert!(!lp.saturated());
        assert_eq!(lp.step(0.0, 0.0), -ki_dt);
    }
}
