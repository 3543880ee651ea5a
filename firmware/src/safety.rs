//! The safety supervisor's parts: the link watchdog, the per-axis I²R
//! thermal estimate, and the overcurrent and tracking checks.
//!
//! The device latches the first fault any of them reports (see
//! [`crate::Device`]); a latched fault zeroes the output at once, except
//! link loss, which ramps the field down under the slew limit (the host is
//! gone, not the hardware, and a controlled ramp is gentler on the robot and
//! the driver).

use helmsman_protocol::{Axis, Fault};

use crate::config::{CoilParams, Config};

/// The link watchdog: expires when no host frame arrived for the timeout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Watchdog {
    last_fed: u64,
    timeout_ticks: u64,
}

impl Watchdog {
    /// A watchdog of `timeout_ticks`, fed at tick zero.
    pub fn new(timeout_ticks: u64) -> Watchdog {
        Watchdog {
            last_fed: 0,
            timeout_ticks: timeout_ticks.max(1),
        }
    }

    /// Host traffic arrived at `now`.
    #[inline]
    pub fn feed(&mut self, now: u64) {
        self.last_fed = self.last_fed.max(now);
    }

    /// Whether more than the timeout has passed since the last feed.
    #[inline]
    pub fn expired(&self, now: u64) -> bool {
        now.saturating_sub(self.last_fed) > self.timeout_ticks
    }
}

/// First-order thermal model of one coil: `tau dT/dt = I² R Rth - T`,
/// T the rise above ambient. Exact for a current held over each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thermal {
    rise_k: f32,
    /// What the last updates added to `rise_k` below its last bit (K).
    /// Near the limit a tick's increment is a few 1e-7 K of a rise of
    /// 60 K, under half a unit in the last place of an `f32`: added
    /// alone, it would be lost and the estimate would stall some 11 K
    /// short of the coil's rise (the reference coil at 10 kHz), never
    /// tripping for currents whose rise passes the limit by less.
    carry: f32,
    /// `1 - exp(-dt / tau)`.
    alpha: f32,
    /// Steady rise per ampere squared, `R Rth` (K/A²).
    k_per_a2: f32,
    limit_k: f32,
}

impl Thermal {
    /// A coil at ambient temperature.
    pub fn new(coil: &CoilParams, dt: f32) -> Thermal {
        Thermal {
            rise_k: 0.0,
            carry: 0.0,
            alpha: -libm::expm1f(-dt / coil.thermal_tau_s),
            k_per_a2: coil.r_ohm * coil.thermal_r_k_per_w,
            limit_k: coil.temp_rise_limit_k,
        }
    }

    /// One tick at current `i` A; returns whether the limit is exceeded.
    #[inline]
    pub fn update(&mut self, i: f32) -> bool {
        let steady = i * i * self.k_per_a2;
        if steady.is_finite() {
            // Compensated (Kahan) addition: the part of the increment the
            // sum rounded away is kept and added on the next tick.
            let increment = (steady - self.rise_k) * self.alpha + self.carry;
            let rise = self.rise_k + increment;
            self.carry = increment - (rise - self.rise_k);
            self.rise_k = rise;
        }
        self.rise_k > self.limit_k
    }

    /// The estimated rise above ambient, K.
    pub fn rise_k(&self) -> f32 {
        self.rise_k
    }
}

/// Per-axis overcurrent, thermal and tracking checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor {
    thermal: [Thermal; 3],
    i_max: [f32; 3],
    tracking_error_a: f32,
    tracking_ticks: u64,
    off_track: [u64; 3],
}

impl Supervisor {
    /// A supervisor for `config` (which should be sanitized).
    pub fn new(config: &Config) -> Supervisor {
        let dt = config.dt();
        let c = &config.coils;
        Supervisor {
            thermal: [
                Thermal::new(&c[0], dt),
                Thermal::new(&c[1], dt),
                Thermal::new(&c[2], dt),
            ],
            i_max: [c[0].i_max, c[1].i_max, c[2].i_max],
            tracking_error_a: config.tracking_error_a,
            tracking_ticks: config.ms_to_ticks(config.tracking_time_ms),
            off_track: [0; 3],
        }
    }

    /// Estimated temperature rise per axis, K.
    pub fn temperature_rise_k(&self) -> [f32; 3] {
        [
            self.thermal[0].rise_k(),
            self.thermal[1].rise_k(),
            self.thermal[2].rise_k(),
        ]
    }

    /// Checks one tick. `current_a` is the coil current (measured, or the
    /// setpoint without sensing), `tracking` whether the current is expected
    /// to follow `current_ref_a` (sensing on and the loop driving).
    ///
    /// Returns the first fault found, axis by axis: a non-finite
    /// measurement counts as a tracking error (the sensor is not to be
    /// believed), then overcurrent, over-temperature, tracking error.
    #[inline]
    pub fn check(
        &mut self,
        current_a: [f32; 3],
        current_ref_a: [f32; 3],
        tracking: bool,
    ) -> Option<Fault> {
        let [x, y, z] = &mut self.thermal;
        // A non-finite reading heats nothing: it is reported instead.
        let heat = current_a.map(|i| if i.is_finite() { i } else { 0.0 });
        let hot = [x.update(heat[0]), y.update(heat[1]), z.update(heat[2])];
        if self.all_clear(current_a, current_ref_a, tracking, hot) {
            // What the axis-by-axis checks below would find: no fault, and
            // every axis on track.
            self.off_track = [0; 3];
            return None;
        }
        self.first_fault(current_a, current_ref_a, tracking, hot)
    }

    /// Whether every axis passes every check this tick (`hot`: each axis's
    /// estimate past its limit), the case of nearly every tick. The axes'
    /// results are combined without short-circuits: no branch per check.
    #[inline]
    fn all_clear(
        &self,
        current_a: [f32; 3],
        current_ref_a: [f32; 3],
        tracking: bool,
        hot: [bool; 3],
    ) -> bool {
        // Sound, not exact: a `false` here only sends the tick through the
        // exact checks (a NaN trip level, say, fails `<=` but trips nothing).
        let clear = |i: f32, reference: f32, i_max: f32, hot: bool| {
            i.is_finite()
                & (i.abs() <= i_max)
                & !hot
                & !(tracking & ((reference - i).abs() > self.tracking_error_a))
        };
        clear(current_a[0], current_ref_a[0], self.i_max[0], hot[0])
            & clear(current_a[1], current_ref_a[1], self.i_max[1], hot[1])
            & clear(current_a[2], current_ref_a[2], self.i_max[2], hot[2])
    }

    /// The checks axis by axis, in their order of priority, counting the
    /// ticks off track; the first fault found is returned.
    fn first_fault(
        &mut self,
        current_a: [f32; 3],
        current_ref_a: [f32; 3],
        tracking: bool,
        hot: [bool; 3],
    ) -> Option<Fault> {
        let mut found = None;
        let axes = Axis::ALL
            .into_iter()
            .zip(current_a.into_iter().zip(current_ref_a))
            .zip(hot.into_iter().zip(&self.i_max))
            .zip(self.off_track.iter_mut());
        for (((axis, (measured, reference)), (hot, &i_max)), off_track) in axes {
            let fault = if !measured.is_finite() {
                Some(Fault::TrackingError { axis })
            } else if measured.abs() > i_max {
                Some(Fault::Overcurrent { axis })
            } else if hot {
                Some(Fault::OverTemperature { axis })
            } else if tracking && (reference - measured).abs() > self.tracking_error_a {
                *off_track = off_track.saturating_add(1);
                if *off_track > self.tracking_ticks {
                    Some(Fault::TrackingError { axis })
                } else {
                    None
                }
            } else {
                *off_track = 0;
                None
            };
            if found.is_none() {
                found = fault;
            }
        }
        found
    }

    /// Forgets the tracking history (after a fault is cleared).
    pub fn reset_tracking(&mut self) {
        self.off_track = [0; 3];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_expires_after_its_timeout_only() {
        let mut w = Watchdog::new(5_000);
        w.feed(100);
        assert!(!w.expired(5_100));
        assert!(w.expired(5_101));
        // An older tick never rewinds it.
        w.feed(50);
        assert!(!w.expired(5_100));
    }

    #[test]
    fn thermal_estimate_settles_at_i2r_rth() {
        let coil = CoilParams {
            thermal_tau_s: 1.0,
            ..CoilParams::REFERENCE
        };
        let mut t = Thermal::new(&coil, 1e-3);
        // 5 A: 60 W, 15 K at 0.25 K/W.
        for _ in 0..10_000 {
            assert!(!t.update(5.0));
        }
        assert!((t.rise_k() - 15.0).abs() < 0.01);
        // One time constant: 63 % of the way.
        let mut t = Thermal::new(&coil, 1e-3);
        for _ in 0..1_000 {
            t.update(5.0);
        }
        assert!((t.rise_k() - 15.0 * (1.0 - (-1.0f32).exp())).abs() < 0.01);
    }

    /// Ticks until the first-order model `steady (1 - e^(-t/tau))` passes
    /// `limit`, at `hz`.
    fn exact_trip_ticks(steady: f64, limit: f64, tau: f64, hz: f64) -> f64 {
        -tau * (1.0 - limit / steady).ln() * hz
    }

    #[test]
    fn the_reference_coils_estimate_trips_when_the_model_does_just_above_the_limit() {
        // At 10 kHz and 600 s a tick adds about 1e-7 of the gap, far below
        // the last bit of a rise near 60 K: without the carry the estimate
        // stalled 5 to 11 K short and 10.0 to 10.9 A never tripped.
        let coil = CoilParams::REFERENCE;
        let k = f64::from(coil.r_ohm * coil.thermal_r_k_per_w);
        for i in [10.2f32, 10.5, 10.9, 12.0] {
            let steady = f64::from(i * i) * k;
            let want = exact_trip_ticks(steady, 60.0, 600.0, 1e4);
            let mut t = Thermal::new(&coil, 1e-4);
            let mut n = 0u64;
            while !t.update(i) {
                n += 1;
                assert!(n < 200_000_000, "{i} A: stalled at {} K", t.rise_k());
            }
            let err = (n as f64 - want) / want;
            assert!(
                err.abs() < 1e-3,
                "{i} A: tripped after {n} ticks, the model {want:.0}"
            );
        }
    }

    #[test]
    fn the_reference_coils_estimate_settles_on_the_steady_rise_below_the_limit() {
        // 9.9 A: 58.8 K, just below the limit. After ten time constants the
        // model is within 3e-3 K of it; so must the estimate be, and it
        // must not trip.
        let coil = CoilParams::REFERENCE;
        let mut t = Thermal::new(&coil, 1e-4);
        for _ in 0..60_000_000u64 {
            assert!(!t.update(9.9));
        }
        let steady = 9.9f32 * 9.9 * coil.r_ohm * coil.thermal_r_k_per_w;
        assert!(
            (t.rise_k() - steady).abs() < 0.01,
            "{} against {steady}",
            t.rise_k()
        );
    }

    #[test]
    fn each_fault_is_reported_on_its_axis() {
        let c = Config::default();
        let mut s = Supervisor::new(&c);
        assert_eq!(s.check([0.0; 3], [0.0; 3], true), None);
        assert_eq!(
            s.check([0.0, 16.0, 0.0], [0.0, 12.0, 0.0], true),
            Some(Fault::Overcurrent { axis: Axis::Y })
        );
        assert_eq!(
            s.check([0.0, 0.0, f32::NAN], [0.0; 3], true),
            Some(Fault::TrackingError { axis: Axis::Z })
        );
        // Off track for the allowed 50 ms (500 ticks) is tolerated, not longer.
        let mut s = Supervisor::new(&c);
        for _ in 0..500 {
            assert_eq!(s.check([0.0; 3], [5.0, 0.0, 0.0], true), None);
        }
        assert_eq!(
            s.check([0.0; 3], [5.0, 0.0, 0.0], true),
            Some(Fault::TrackingError { axis: Axis::X })
        );
        // Not tracking (sensing off or the loop idle): no tracking fault.
        let mut s = Supervisor::new(&c);
        for _ in 0..1_000 {
            assert_eq!(s.check([0.0; 3], [5.0, 0.0, 0.0], false), None);
        }
    }

    #[test]
    fn over_temperature_latches_when_the_estimate_passes_the_limit() {
        let coil = CoilParams {
            thermal_tau_s: 0.1,
            ..CoilParams::reference_for(30.0)
        };
        let c = Config {
            coils: [coil; 3],
            ..Config::default()
        };
        let mut s = Supervisor::new(&c);
        // 17 A: 694 W, 173 K steady; the 60 K limit is passed within 0.1 s.
        let mut fault = None;
        for n in 0..2_000 {
            if let Some(f) = s.check([17.0, 0.0, 0.0], [17.0, 0.0, 0.0], true) {
                fault = Some((n, f));
                break;
            }
        }
        let (n, f) = fault.expect("no fault");
        assert_eq!(f, Fault::OverTemperature { axis: Axis::X });
        // t = -tau ln(1 - 60/173.4) = 42.5 ms.
        assert!((420..=430).contains(&n), "{n}");
    }

    #[test]
    fn each_check_fires_only_past_its_bound() {
        let c = Config::default();
        let mut s = Supervisor::new(&c);
        // At the 18 A trip exactly: not an overcurrent; past it, one.
        assert_eq!(s.check([-18.0, 0.0, 0.0], [0.0; 3], false), None);
        assert_eq!(
            s.check([18.001, 0.0, 0.0], [0.0; 3], false),
            Some(Fault::Overcurrent { axis: Axis::X })
        );
        // Off track by exactly the 1 A allowed, for ever: no fault; by a
        // hair more, a fault after the allowed 500 ticks.
        let mut s = Supervisor::new(&c);
        for _ in 0..2_000 {
            assert_eq!(s.check([0.0, 4.0, 0.0], [0.0, 5.0, 0.0], true), None);
        }
        for _ in 0..500 {
            assert_eq!(s.check([0.0, 3.99, 0.0], [0.0, 5.0, 0.0], true), None);
        }
        assert_eq!(
            s.check([0.0, 3.99, 0.0], [0.0, 5.0, 0.0], true),
            Some(Fault::TrackingError { axis: Axis::Y })
        );
        // On track at a large current: no fault, however long.
        let mut s = Supervisor::new(&c);
        for _ in 0..2_000 {
            assert_eq!(s.check([0.0, 0.0, 7.0], [0.0, 0.0, 7.0], true), None);
        }
        // The temperature estimate is reported per axis.
        let t = s.temperature_rise_k();
        assert!(t[0] == 0.0 && t[1] == 0.0 && t[2] > 0.0, "{t:?}");
    }

    #[test]
    fn the_fast_path_takes_exactly_the_ticks_every_check_passes() {
        // Default coils: an 18 A trip; 1 A off track allowed.
        let s = Supervisor::new(&Config::default());
        let cool = [false; 3];
        let ok = [1.0, -2.0, 0.5];
        assert!(s.all_clear(ok, ok, true, cool));
        // Off track, but not tracking (sensing off or the loop idle).
        assert!(s.all_clear(ok, [5.0; 3], false, cool));
        // At each bound exactly: still clear, as for the exact checks.
        let [ix, iy, iz] = s.i_max;
        assert!(s.all_clear([ix, -iy, 0.0], [ix - 1.0, 1.0 - iy, 1.0], true, cool));
        assert!(s.all_clear([-ix, iy, iz], [1.0 - ix, iy - 1.0, iz], true, cool));
        for axis in 0..3 {
            let with = |v: f32| {
                let mut a = ok;
                a[axis] = v;
                a
            };
            let mut hot = cool;
            hot[axis] = true;
            assert!(!s.all_clear(ok, ok, true, hot), "hot {axis}");
            let trip = s.i_max[axis] * 1.01;
            for bad in [f32::NAN, f32::INFINITY, trip, -trip] {
                assert!(
                    !s.all_clear(with(bad), with(bad), false, cool),
                    "{bad} {axis}"
                );
            }
            for off in [1.001, -1.001] {
                let reference = with(ok[axis] + off);
                assert!(!s.all_clear(ok, reference, true, cool), "{off} {axis}");
            }
        }
    }

    #[test]
    fn the_exact_checks_keep_their_bounds_when_another_axis_fails() {
        // Y off track (not yet for long enough to trip) sends each tick
        // through the axis-by-axis checks; X sits exactly at its trip and
        // on track, Z exactly the allowed 1 A off track. Neither counts.
        let mut s = Supervisor::new(&Config::default());
        let ix = s.i_max[0];
        for _ in 0..10 {
            assert_eq!(s.check([ix, 0.0, 4.0], [ix, 5.0, 5.0], true), None);
        }
        assert_eq!(s.off_track, [0, 10, 0]);
    }

    #[test]
    fn reset_tracking_forgets_the_time_off_track() {
        let mut s = Supervisor::new(&Config::default());
        for _ in 0..400 {
            assert_eq!(s.check([0.0; 3], [5.0, 0.0, 0.0], true), None);
        }
        s.reset_tracking();
        for _ in 0..500 {
            assert_eq!(s.check([0.0; 3], [5.0, 0.0, 0.0], true), None);
        }
        assert!(s.check([0.0; 3], [5.0, 0.0, 0.0], true).is_some());
    }

    #[test]
    fn the_temperature_limit_is_passed_only_above_it() {
        // 1 ohm, 1 K/W: 4 A settles at 16 K. A period far longer than the
        // time constant settles in one update, exactly.
        let coil = CoilParams {
            r_ohm: 1.0,
            thermal_r_k_per_w: 1.0,
            thermal_tau_s: 1.0,
            temp_rise_limit_k: 16.0,
            ..CoilParams::REFERENCE
        };
        let mut t = Thermal::new(&coil, 1_000.0);
        assert!(!t.update(4.0));
        assert_eq!(t.rise_k(), 16.0);
        assert!(t.update(4.001));
        assert!(!t.update(-4.0));
        // A non-finite square leaves the estimate where it was.
        assert!(!t.update(f32::MAX));
        assert_eq!(t.rise_k(), 16.0);
    }
}
