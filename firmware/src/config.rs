//! Static configuration of one device, and its identity.

use helmsman_protocol::limits::FIELD_LIMIT_MT;

/// Electrical, magnetic and thermal parameters of one coil pair.
///
/// The defaults are the reference rig of the physics brief (§1): a 10 cm
/// radius pair giving 20 mT at 10 A, 33 mH, 2.4 ohm, on a 48 V driver. The
/// thermal parameters are not in the brief; they are a plausible lumped
/// model of such a pair (see [`CoilParams::REFERENCE`]) and are meant to be
/// replaced by measured values for a real rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilParams {
    /// Field at the centre per ampere, mT/A (the calibration of this axis).
    pub mt_per_a: f32,
    /// Series resistance of the pair, ohm.
    pub r_ohm: f32,
    /// Series inductance of the pair, henry.
    pub l_h: f32,
    /// Largest voltage magnitude the driver can apply, volt.
    pub v_max: f32,
    /// Overcurrent trip: a measured |I| above this latches `Overcurrent`, A.
    pub i_max: f32,
    /// Thermal resistance coil-to-ambient, K/W.
    pub thermal_r_k_per_w: f32,
    /// Thermal time constant of the coil, s.
    pub thermal_tau_s: f32,
    /// Temperature rise above ambient that latches `OverTemperature`, K.
    pub temp_rise_limit_k: f32,
}

impl CoilParams {
    /// The reference pair. Thermal model: 0.25 K/W and 600 s, so 240 W
    /// (10 A, the continuous rating) settles at the 60 K limit, and 15 A
    /// reaches it after about six minutes.
    pub const REFERENCE: CoilParams = CoilParams {
        mt_per_a: 2.0,
        r_ohm: 2.4,
        l_h: 0.033,
        v_max: 48.0,
        i_max: 18.0,
        thermal_r_k_per_w: 0.25,
        thermal_tau_s: 600.0,
        temp_rise_limit_k: 60.0,
    };

    /// The reference pair with the overcurrent trip at 120 % of the current
    /// that gives `limit_mt`.
    pub fn reference_for(limit_mt: f32) -> CoilParams {
        let r = CoilParams::REFERENCE;
        CoilParams {
            i_max: 1.2 * limit_mt / r.mt_per_a,
            ..r
        }
    }

    /// Replaces every value outside its range in [`CoilParams::RANGES`]
    /// (non-finite and non-positive values included) by the reference
    /// value, so that no later division by a parameter, or reciprocal of
    /// one taken once, can overflow.
    pub fn sanitized(self) -> CoilParams {
        let r = CoilParams::REFERENCE;
        let [mt, ohm, h, v, i, rth, tau, rise] = CoilParams::RANGES;
        let within = |v: f32, (lo, hi): (f32, f32), d: f32| {
            if v >= lo && v <= hi {
                v
            } else {
                d
            }
        };
        CoilParams {
            mt_per_a: within(self.mt_per_a, mt, r.mt_per_a),
            r_ohm: within(self.r_ohm, ohm, r.r_ohm),
            l_h: within(self.l_h, h, r.l_h),
            v_max: within(self.v_max, v, r.v_max),
            i_max: within(self.i_max, i, r.i_max),
            thermal_r_k_per_w: within(self.thermal_r_k_per_w, rth, r.thermal_r_k_per_w),
            thermal_tau_s: within(self.thermal_tau_s, tau, r.thermal_tau_s),
            temp_rise_limit_k: within(self.temp_rise_limit_k, rise, r.temp_rise_limit_k),
        }
    }

    /// The accepted range of each parameter, in field order: wide enough
    /// for any coil pair on a bench, narrow enough that the device's
    /// reciprocals and products of them stay finite in `f32`.
    pub const RANGES: [(f32, f32); 8] = [
        (1e-3, 1e3), // mt_per_a
        (1e-3, 1e3), // r_ohm
        (1e-6, 1e1), // l_h
        (1e-1, 1e4), // v_max
        (1e-3, 1e4), // i_max
        (1e-4, 1e3), // thermal_r_k_per_w
        (1e-3, 1e6), // thermal_tau_s
        (1e-2, 1e3), // temp_rise_limit_k
    ];
}

/// The least slew step per tick a sanitized configuration allows, in units
/// in the last place of the axis's field limit ([`Config::sanitized`]).
pub const MIN_STEP_ULPS: f32 = 64.0;

/// The spacing of `f32` values just above `|x|` (the unit in the last
/// place; for a finite `x`).
pub fn ulp(x: f32) -> f32 {
    let a = x.abs();
    f32::from_bits(a.to_bits() + 1) - a
}

/// Default slew limit on every axis, mT/s.
///
/// Conservative: the reference pair at the x axis's full 30 mT (15 A) has
/// 12 V of the 48 V left above `R I`, enough for about 730 mT/s; 500 mT/s
/// keeps the current loop out of voltage saturation on every axis at every
/// field, so the field follows its setpoint. A 20 mT square-wave edge then
/// takes 40 ms, well inside a 2 Hz crawling half-period.
pub const DEFAULT_SLEW_MT_PER_S: f32 = 500.0;

/// Default control ticks per second: the boards' control interrupt rate.
pub const DEFAULT_TICK_HZ: u32 = 10_000;

/// Static configuration of one device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Control ticks per second (default [`DEFAULT_TICK_HZ`]).
    pub tick_hz: u32,
    /// Peak field per axis, mT; never above `protocol::limits::FIELD_LIMIT_MT`
    /// (a higher value is lowered to it).
    pub limits_mt: [f32; 3],
    /// Slew limit per axis, mT/s (default [`DEFAULT_SLEW_MT_PER_S`]).
    pub slew_mt_per_s: [f32; 3],
    /// Optional limit on |B| over the three axes, mT.
    pub magnitude_limit_mt: Option<f32>,
    /// Link watchdog timeout, ms (default 500).
    pub watchdog_ms: u32,
    /// Coil parameters per axis.
    pub coils: [CoilParams; 3],
    /// Target 10-90 % rise time of the current loop, s (default 5 ms, a
    /// third of the reference coil's L/R of 14 ms).
    pub current_rise_time_s: f32,
    /// Whether coil currents are measured. Without sensing the current loop
    /// runs on feed-forward alone and the tracking check is off.
    pub current_sense: bool,
    /// A |measured - setpoint| current error above this, A ...
    pub tracking_error_a: f32,
    /// ... held for longer than this, ms, latches `TrackingError`.
    pub tracking_time_ms: u32,
    /// The largest current each axis's sensing can report, A (where its
    /// ADC or amplifier saturates); `f32::INFINITY` (the default) for a
    /// board whose sensing does not saturate within the coils' range.
    /// A saturated reading cannot show an overcurrent, so
    /// [`Config::sanitized`] lowers each overcurrent trip to at most
    /// [`SENSE_RANGE_USE`] of this.
    pub sense_range_a: [f32; 3],
    /// The most timer ticks that may be pending beyond the one being run
    /// (the board's report to [`crate::Device::note_timing`]) before the
    /// device latches `TickOverrun` (default 2: the tick may run up to two
    /// periods late, 200 us at 10 kHz, before the current loop's timing is
    /// no longer believed). `u32::MAX` turns the check off, for a board
    /// whose clock may lag on purpose (an emulator on a loaded host).
    pub max_tick_backlog: u32,
}

/// The share of a sensing range an overcurrent trip may use: a trip above
/// it would sit where the reading is near saturation and may never show it.
pub const SENSE_RANGE_USE: f32 = 0.9;

/// The least ratio of the overcurrent trip to the current of the field
/// limit ([`Config::sanitized`] lowers the field limit to keep it).
///
/// The current reference never exceeds the field limit's current (the
/// limiter clamps the field, and the reference is the field over `mt_per_a`);
/// the measured current may pass it by the loop's tracking error (at most
/// `tracking_error_a`, 1 A by default, for `tracking_time_ms`) or a
/// driver fault, and the trip sits above that. The reference rig's trip is
/// 1.2 times the limit's current ([`CoilParams::reference_for`]).
pub const MIN_TRIP_MARGIN: f32 = 1.1;

/// `i_max` lowered to [`SENSE_RANGE_USE`] of `range_a`; a range that is not
/// positive (NaN included) gives the smallest accepted trip.
fn trip_within_sensing(i_max: f32, range_a: f32) -> f32 {
    let lowest = CoilParams::RANGES[4].0;
    if range_a > 0.0 {
        i_max.min(SENSE_RANGE_USE * range_a).max(lowest)
    } else {
        lowest
    }
}

/// The largest field limit of `coil` whose current stays
/// [`MIN_TRIP_MARGIN`] below its trip.
fn reachable_limit_mt(coil: &CoilParams) -> f32 {
    coil.i_max / MIN_TRIP_MARGIN * coil.mt_per_a
}

impl Default for Config {
    /// The reference rig of the physics brief §1 at 10 kHz.
    fn default() -> Self {
        Config {
            tick_hz: DEFAULT_TICK_HZ,
            limits_mt: FIELD_LIMIT_MT,
            slew_mt_per_s: [DEFAULT_SLEW_MT_PER_S; 3],
            magnitude_limit_mt: None,
            watchdog_ms: 500,
            coils: [
                CoilParams::reference_for(FIELD_LIMIT_MT[0]),
                CoilParams::reference_for(FIELD_LIMIT_MT[1]),
                CoilParams::reference_for(FIELD_LIMIT_MT[2]),
            ],
            current_rise_time_s: 0.005,
            current_sense: true,
            tracking_error_a: 1.0,
            tracking_time_ms: 50,
            sense_range_a: [f32::INFINITY; 3],
            max_tick_backlog: 2,
        }
    }
}

impl Config {
    /// This configuration made safe to run: limits lowered to the rig's hard
    /// limits (and a non-finite or negative limit to zero), non-positive or
    /// non-finite rates and times replaced by their defaults, a zero tick
    /// rate raised to 1 Hz. The device always runs a sanitized copy.
    ///
    /// Then, per axis, the two rules that keep the overcurrent trip able to
    /// fire and the field limit reachable:
    ///
    /// * the trip `i_max` is lowered to at most [`SENSE_RANGE_USE`] of the
    ///   axis's `sense_range_a` (a range that is not a positive number,
    ///   NaN included, lowers it to the smallest accepted trip, so such a
    ///   device faults on any current rather than run without the check);
    /// * the field limit is lowered until its current, `limit / mt_per_a`,
    ///   is at most the trip divided by [`MIN_TRIP_MARGIN`], so that a
    ///   field the device accepts can be held without tripping;
    /// * the slew limit is raised, if it is below, to the least whose step
    ///   per tick is [`MIN_STEP_ULPS`] units in the last place of the field
    ///   limit: the limiter adds its step to an `f32` setpoint, whose sum
    ///   rounds by up to half a unit in the last place, so a much smaller
    ///   step would be distorted by the rounding, and one below half a unit
    ///   lost to it (the ramp would stall). At 10 kHz that is 1.2 mT/s for
    ///   a 30 mT limit; a tick then moves within 0.8 % of its step.
    pub fn sanitized(self) -> Config {
        let d = Config::default();
        let pos = |v: f32, dflt: f32| if v.is_finite() && v > 0.0 { v } else { dflt };
        let mut c = self;
        c.tick_hz = c.tick_hz.max(1);
        let axes = c
            .limits_mt
            .iter_mut()
            .zip(c.slew_mt_per_s.iter_mut())
            .zip(c.coils.iter_mut())
            .zip(FIELD_LIMIT_MT.iter().zip(&c.sense_range_a));
        for (((limit, slew), coil), (&hard, &range)) in axes {
            let l = *limit;
            *limit = if l.is_finite() && l > 0.0 {
                l.min(hard)
            } else {
                0.0
            };
            *slew = pos(*slew, DEFAULT_SLEW_MT_PER_S);
            *coil = coil.sanitized();
            coil.i_max = trip_within_sensing(coil.i_max, range);
            *limit = limit.min(reachable_limit_mt(coil));
            let least = MIN_STEP_ULPS * ulp(*limit) * c.tick_hz as f32;
            if *slew < least {
                *slew = least;
            }
        }
        c.magnitude_limit_mt = match c.magnitude_limit_mt {
            Some(m) if m.is_finite() => Some(m.max(0.0)),
            Some(_) => Some(0.0),
            None => None,
        };
        c.current_rise_time_s = pos(c.current_rise_time_s, d.current_rise_time_s);
        c.tracking_error_a = pos(c.tracking_error_a, d.tracking_error_a);
        c
    }

    /// Control period, s.
    pub fn dt(&self) -> f32 {
        1.0 / self.tick_hz.max(1) as f32
    }

    /// `ms` milliseconds in ticks, rounded up (at least one tick for a
    /// non-zero time).
    pub fn ms_to_ticks(&self, ms: u32) -> u64 {
        (ms as u64 * self.tick_hz as u64).div_ceil(1000)
    }

    /// Longest time, in ticks, the slew limiter needs to bring every axis
    /// from its limit to zero: the bound on a controlled ramp-down. Per axis
    /// `ceil(limit / (step - ulp(limit) / 2))`, where `step = slew /
    /// tick_hz` is the limiter's own `f32` step: the setpoint plus the step
    /// rounds to the nearest `f32`, so a tick moves by at least the step
    /// less half a unit in the last place of the limit. The largest over
    /// the axes, plus one tick. Saturates at `u64::MAX` for an unsanitized
    /// configuration whose step the rounding could swallow.
    pub fn ramp_down_ticks(&self) -> u64 {
        let dt = self.dt();
        let mut worst = 0u64;
        for (&limit, &slew) in self.limits_mt.iter().zip(&self.slew_mt_per_s) {
            let least = f64::from(slew * dt) - 0.5 * f64::from(ulp(limit));
            let ticks = if limit <= 0.0 {
                0
            } else if least > 0.0 {
                // Saturating: `as` clamps a quotient past u64::MAX.
                libm::ceil(f64::from(limit) / least) as u64
            } else {
                u64::MAX
            };
            worst = worst.max(ticks);
        }
        worst.saturating_add(1)
    }
}

/// What the device tells the host about itself in `Info`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// Firmware name, e.g. `helmsman-qemu` (at most 24 bytes are sent).
    pub firmware: &'static str,
    /// Firmware version, semver (at most 16 bytes are sent).
    pub version: &'static str,
    /// Capability bits, `helmsman_protocol::Info::CAP_*`.
    pub capabilities: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Device;

    #[test]
    fn parameters_out_of_range_take_the_reference_value() {
        let r = CoilParams::REFERENCE;
        let absurd = CoilParams {
            mt_per_a: 1e-30,
            r_ohm: f32::NAN,
            l_h: 1e30,
            v_max: -1.0,
            i_max: 0.0,
            thermal_r_k_per_w: f32::INFINITY,
            thermal_tau_s: 1e9,
            temp_rise_limit_k: 1e-9,
        };
        assert_eq!(absurd.sanitized(), r);
        // The reference and the ends of each range are kept.
        assert_eq!(r.sanitized(), r);
        let [mt, ..] = CoilParams::RANGES;
        for v in [mt.0, mt.1] {
            let c = CoilParams { mt_per_a: v, ..r };
            assert_eq!(c.sanitized(), c);
        }
    }

    #[test]
    fn rates_and_times_that_are_not_positive_numbers_take_their_defaults() {
        // An infinite slew would be no slew limit, a zero or negative
        // tracking error a tracking fault on every tick, a zero rise time
        // a current loop of infinite gain: each takes the default.
        let d = Config::default();
        for bad in [0.0, -0.0, -1.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            let c = Config {
                slew_mt_per_s: [bad, 250.0, bad],
                current_rise_time_s: bad,
                tracking_error_a: bad,
                ..d
            }
            .sanitized();
            assert_eq!(
                c.slew_mt_per_s,
                [DEFAULT_SLEW_MT_PER_S, 250.0, DEFAULT_SLEW_MT_PER_S],
                "{bad}"
            );
            assert_eq!(c.current_rise_time_s, d.current_rise_time_s, "{bad}");
            assert_eq!(c.tracking_error_a, d.tracking_error_a, "{bad}");
        }
        // The smallest positive values are kept (the slew raised to the
        // least that moves, the others as they are).
        let tiny = Config {
            current_rise_time_s: f32::MIN_POSITIVE,
            tracking_error_a: f32::MIN_POSITIVE,
            ..d
        }
        .sanitized();
        assert_eq!(tiny.current_rise_time_s, f32::MIN_POSITIVE);
        assert_eq!(tiny.tracking_error_a, f32::MIN_POSITIVE);
    }

    #[test]
    fn a_magnitude_limit_that_is_not_a_number_at_least_zero_becomes_zero() {
        // An infinite bound on |B| would be no bound: like a NaN or a
        // negative one it becomes zero, which holds every axis at zero.
        let magnitude = |m| {
            Config {
                magnitude_limit_mt: m,
                ..Config::default()
            }
            .sanitized()
            .magnitude_limit_mt
        };
        for bad in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -1.0] {
            assert_eq!(magnitude(Some(bad)), Some(0.0), "{bad}");
        }
        assert_eq!(magnitude(Some(12.5)), Some(12.5));
        assert_eq!(magnitude(Some(0.0)), Some(0.0));
        assert_eq!(magnitude(None), None);
    }

    #[test]
    fn the_trip_stays_inside_the_sensing_range_and_the_limit_below_the_trip() {
        // The reference rig keeps its limits and trips (1.2 times the
        // limit's current is above the 1.1 margin).
        let d = Config::default().sanitized();
        assert_eq!(d.limits_mt, FIELD_LIMIT_MT);
        assert_eq!(d.coils, Config::default().coils);
        // Sensing that saturates at 16.5 A (the NUCLEO-F446RE's): x's
        // 18 A trip could never be seen, so it comes down to 14.85 A, and
        // x's limit to the field whose current is 1.1 times below that.
        let c = Config {
            sense_range_a: [16.5; 3],
            ..Config::default()
        }
        .sanitized();
        let trips = c.coils.map(|c| c.i_max);
        assert!((trips[0] - 14.85).abs() < 1e-4, "{trips:?}");
        assert!(
            (trips[1] - 14.85).abs() < 1e-4 && trips[2] == 9.0,
            "{trips:?}"
        );
        assert!((c.limits_mt[0] - 27.0).abs() < 1e-4, "{:?}", c.limits_mt);
        assert_eq!(&c.limits_mt[1..], &[25.0, 15.0]);
        for i in 0..3 {
            assert!(c.coils[i].i_max <= SENSE_RANGE_USE * 16.5);
            let current = c.limits_mt[i] / c.coils[i].mt_per_a;
            assert!(current * MIN_TRIP_MARGIN <= c.coils[i].i_max * 1.000_001);
        }
        // A trip below the limit's current lowers the limit the same way.
        let low = Config {
            coils: [CoilParams {
                i_max: 11.0,
                ..CoilParams::REFERENCE
            }; 3],
            ..Config::default()
        }
        .sanitized();
        assert!(
            (low.limits_mt[0] - 20.0).abs() < 1e-4,
            "{:?}",
            low.limits_mt
        );
        assert_eq!(low.limits_mt[2], 15.0);
        // A range that is not a positive number gives the smallest trip:
        // such a device faults on any current instead of running unwatched.
        for bad in [0.0, -1.0, f32::NAN] {
            let c = Config {
                sense_range_a: [bad, 16.5, f32::INFINITY],
                ..Config::default()
            }
            .sanitized();
            assert_eq!(c.coils[0].i_max, CoilParams::RANGES[4].0, "{bad}");
            assert_eq!(c.coils[2].i_max, 9.0);
        }
    }

    #[test]
    fn a_device_at_the_ends_of_the_ranges_stays_finite() {
        // The reciprocals and products the device takes once are finite at
        // every corner of the ranges, so a tick's outputs are too.
        let [mt, ohm, h, v, i, rth, tau, rise] = CoilParams::RANGES;
        for corner in 0..256u32 {
            let pick =
                |bit: u32, (lo, hi): (f32, f32)| if corner >> bit & 1 == 0 { lo } else { hi };
            let coil = CoilParams {
                mt_per_a: pick(0, mt),
                r_ohm: pick(1, ohm),
                l_h: pick(2, h),
                v_max: pick(3, v),
                i_max: pick(4, i),
                thermal_r_k_per_w: pick(5, rth),
                thermal_tau_s: pick(6, tau),
                temp_rise_limit_k: pick(7, rise),
            };
            let config = Config {
                coils: [coil; 3],
                ..Config::default()
            };
            let identity = Identity {
                firmware: "t",
                version: "0",
                capabilities: 0,
            };
            let mut d = Device::<4>::new(config, identity);
            // Hold 1 mT, or half the axis's limit where the trip lowered
            // it below that, on every axis, so that the current loops and
            // the thermal model run.
            let mut wire = [0u8; helmsman_protocol::MAX_FRAME_LEN];
            let hold_mt = d.config().limits_mt.map(|l| (l / 2.0).min(1.0));
            let hold = helmsman_protocol::HostMessage::SetWaveforms {
                axes: hold_mt.map(helmsman_protocol::Waveform::constant),
            };
            let n = helmsman_protocol::frame::encode(1, &hold, &mut wire).unwrap();
            d.receive(0, &wire[..n]);
            for now in 0..3 {
                let out = d.tick(now, [0.0; 3]);
                let mut all = out
                    .setpoint_mt
                    .iter()
                    .chain(&out.current_ref_a)
                    .chain(&out.voltage_v);
                assert!(all.all(|x| x.is_finite()), "corner {corner}: {out:?}");
            }
            let holding = d.status().setpoint_mt.iter().all(|&b| b > 0.0);
            assert!(holding, "corner {corner}: not holding");
            assert!(d.status().temperature_rise_k.iter().all(|t| t.is_finite()));
        }
    }
}
