//! The electrical plant of one axis: an R-L load behind a voltage-limited driver.

/// One coil pair as seen by its driver: `L dI/dt = V - R I`, with the
/// applied voltage clamped to `±v_supply`.
///
/// [`step`](Self::step) holds the voltage constant over the step (as a PWM
/// or DAC output does between control ticks) and solves the linear ODE
/// exactly, `I(t + dt) = V/R + (I - V/R) e^(-dt R/L)`. The update is a
/// convex combination of the old current and the steady-state current, so
/// it is stable and overshoot-free for any step, from nanoseconds to hours.
#[derive(Debug, Clone, Copy)]
pub struct AxisPlant {
    r_ohm: f64,
    l_h: f64,
    v_supply_v: f64,
    current_a: f64,
    applied_v: f64,
    /// `1 / R`: a multiplication per step instead of a division.
    conductance: f64,
    /// The last step (NaN before the first) and its weight `1 - e^(-dt/τ)`:
    /// a rig steps at one control period, so the exponential is taken once,
    /// not every tick.
    last_dt: f64,
    weight: f64,
}

impl AxisPlant {
    /// A plant at zero current.
    ///
    /// # Panics
    /// If `r_ohm`, `l_h` or `v_supply_v` is not finite and positive: a plant
    /// without resistance or inductance has no meaningful dynamics here, and
    /// [`super::Pair::validate`] reports the same condition as an error.
    pub fn new(r_ohm: f64, l_h: f64, v_supply_v: f64) -> Self {
        for (what, v) in [("R", r_ohm), ("L", l_h), ("supply", v_supply_v)] {
            assert!(
                v.is_finite() && v > 0.0,
                "{what} must be finite and positive, got {v}"
            );
        }
        Self {
            r_ohm,
            l_h,
            v_supply_v,
            current_a: 0.0,
            applied_v: 0.0,
            conductance: 1.0 / r_ohm,
            last_dt: f64::NAN,
            weight: 0.0,
        }
    }

    /// Advances by `dt_s` seconds with the driver commanded to `v_command`
    /// volts, and returns the voltage actually applied.
    ///
    /// The command is clamped to `±v_supply`. A NaN command applies 0 V (a
    /// driver given garbage disables its output rather than passing it on).
    /// A step that is not finite and positive changes nothing.
    pub fn step(&mut self, v_command: f64, dt_s: f64) -> f64 {
        // Compared rather than `max`/`min`, which also order NaN against
        // a number on every call: this is every tick's path, and NaN is
        // taken apart first.
        let v = if v_command.is_nan() {
            0.0
        } else if v_command > self.v_supply_v {
            self.v_supply_v
        } else if v_command < -self.v_supply_v {
            -self.v_supply_v
        } else {
            v_command
        };
        self.applied_v = v;
        // The step is checked when it is new (NaN, the first, never equals
        // one): a cached one was valid.
        if dt_s != self.last_dt {
            if !(dt_s.is_finite() && dt_s > 0.0) {
                return v;
            }
            // 1 - e^(-x) by expm1 keeps tiny steps exact instead of
            // rounding to 0.
            self.weight = -(-dt_s / self.tau_s()).exp_m1();
            self.last_dt = dt_s;
        }
        self.current_a += (v * self.conductance - self.current_a) * self.weight;
        v
    }

    /// Coil current, A.
    pub fn current(&self) -> f64 {
        self.current_a
    }

    /// Sets the current, for starting a scene from a state other than rest.
    pub fn set_current(&mut self, current_a: f64) {
        self.current_a = current_a;
    }

    /// The voltage applied by the last step, V.
    pub fn applied_voltage(&self) -> f64 {
        self.applied_v
    }

    /// Resistance, ohm.
    pub fn r_ohm(&self) -> f64 {
        self.r_ohm
    }

    /// Inductance, H.
    pub fn l_h(&self) -> f64 {
        self.l_h
    }

    /// Driver supply voltage, V.
    pub fn v_supply(&self) -> f64 {
        self.v_supply_v
    }

    /// Time constant `L / R`, s.
    pub fn tau_s(&self) -> f64 {
        self.l_h / self.r_ohm
    }

    /// The largest steady current the driver can hold, `v_supply / R`, A.
    pub fn max_current(&self) -> f64 {
        self.v_supply_v / self.r_ohm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> AxisPlant {
        AxisPlant::new(2.4, 0.033, 48.0)
    }

    #[test]
    fn step_response_is_the_analytic_exponential() {
        let mut p = plant();
        let tau = p.tau_s();
        let dt = 1e-4;
        let v = 12.0;
        for k in 1..=500 {
            p.step(v, dt);
            let t = k as f64 * dt;
            let want = v / 2.4 * (1.0 - (-t / tau).exp());
            assert!((p.current() - want).abs() < 1e-12, "t {t}");
        }
    }

    #[test]
    fn step_size_does_not_change_the_result() {
        // The update is exact for a held voltage: one step of 50 ms equals
        // 5000 steps of 10 µs.
        let (mut a, mut b) = (plant(), plant());
        a.step(30.0, 0.05);
        for _ in 0..5000 {
            b.step(30.0, 1e-5);
        }
        assert!((a.current() - b.current()).abs() < 1e-10);
    }

    #[test]
    fn voltage_saturates_at_the_supply() {
        let mut p = plant();
        assert_eq!(p.step(1e6, 1e-3), 48.0);
        assert_eq!(p.applied_voltage(), 48.0);
        let want = 48.0 / 2.4 * (1.0 - (-1e-3 / p.tau_s()).exp());
        assert!((p.current() - want).abs() < 1e-12);
        assert_eq!(p.step(-1e6, 1e-3), -48.0);
        // Held at full voltage for a long time the current is V/R, no more.
        p.step(1e9, 100.0);
        assert!((p.current() - p.max_current()).abs() < 1e-12);
    }

    #[test]
    fn rise_time_matches_the_representative_rig() {
        // physics.md §1: 48 V into 33 mH / 2.4 Ω reaches 10 A in about 10 ms.
        let mut p = plant();
        let dt = 1e-5;
        let mut t = 0.0;
        while p.current() < 10.0 {
            p.step(48.0, dt);
            t += dt;
        }
        let want = -p.tau_s() * (1.0 - 10.0 * 2.4 / 48.0f64).ln();
        assert!((t - want).abs() <= dt, "{t} vs {want}");
        assert!((0.008..0.012).contains(&t));
    }

    #[test]
    fn huge_and_degenerate_steps_stay_finite() {
        let mut p = plant();
        p.step(48.0, 1e300);
        assert!((p.current() - 20.0).abs() < 1e-12);
        p.step(f64::NAN, 1.0);
        assert_eq!(p.applied_voltage(), 0.0);
        assert!(p.current().abs() < 1e-6);
        let before = p.current();
        p.step(48.0, -1.0);
        p.step(48.0, f64::NAN);
        assert_eq!(p.current(), before);
        // A step far below the time constant still moves the current.
        p.set_current(0.0);
        p.step(48.0, 1e-15);
        assert!(p.current() > 0.0);
    }

    #[test]
    #[should_panic(expected = "R must be finite and positive")]
    fn zero_resistance_is_rejected() {
        AxisPlant::new(0.0, 0.01, 24.0);
    }
}
