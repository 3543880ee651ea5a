//! The shape of U_total over the tilt angle: stationary points refined
//! beyond the grid, bistability, the stiffness of the two states, and the
//! slit or hinge width where bistability appears or disappears.

use std::f64::consts::FRAC_PI_2;

use super::energy::{d2energy, denergy};
use super::params::UnitParams;
use super::solve::{bisect, maximise};

/// Grid intervals over 0..90° used to bracket stationary points (0.1°).
/// Refinement then goes to f64 resolution, so the grid only has to separate
/// neighbouring stationary points.
pub const GRID: usize = 900;

/// Whether a stationary point is a minimum or a maximum of U_total.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A local minimum: a stable state.
    Min,
    /// A local maximum: the energy barrier between states.
    Max,
}

/// Stationary points of U_total in [0, 90°], ascending, as (θa in rad, kind).
/// θa = 0 is one exactly (dU/dθa vanishes there analytically); interior
/// points are sign changes of dU/dθa refined by bisection.
pub fn stationary_points(p: &UnitParams) -> Vec<(f64, Kind)> {
    let f = |t: f64| denergy(p, t);
    let mut out = Vec::new();
    let scale = d2energy(p, 0.0).abs().max(f64::MIN_POSITIVE);
    if f(0.0).abs() <= 1e-12 * scale {
        let kind = if d2energy(p, 0.0) >= 0.0 {
            Kind::Min
        } else {
            Kind::Max
        };
        out.push((0.0, kind));
    }
    let h = FRAC_PI_2 / GRID as f64;
    let mut a = h;
    let mut fa = f(a);
    for i in 2..=GRID {
        let b = if i == GRID { FRAC_PI_2 } else { h * i as f64 };
        let fb = f(b);
        if fa != 0.0 && (fb == 0.0 || (fa < 0.0) != (fb < 0.0)) {
            let t = bisect(f, a, b);
            let kind = if fa > 0.0 { Kind::Max } else { Kind::Min };
            out.push((t, kind));
        }
        a = b;
        fa = fb;
    }
    out
}

/// The smallest slope dU/dθa over (0, 90°] and where it is. The unit is
/// bistable exactly when this is negative: dU/dθa rises from 0 at θa = 0, so
/// a negative slope means a barrier followed by a second minimum (inside the
/// range or at the 90° stop). Unlike counting stationary points, the value
/// changes continuously with the parameters, so it can be bisected.
pub fn min_slope(p: &UnitParams) -> (f64, f64) {
    let (t, v) = maximise(|t| -denergy(p, t), 0.0, FRAC_PI_2, GRID);
    (t, -v)
}

/// Whether the unit has two stable states: State \[0\] at θa = 0 and a second
/// one beyond an energy barrier.
pub fn is_bistable(p: &UnitParams) -> bool {
    d2energy(p, 0.0) > 0.0 && min_slope(p).1 < 0.0
}

/// The zero-field energy barrier (the first interior maximum), if any.
pub fn barrier(p: &UnitParams) -> Option<f64> {
    stationary_points(p)
        .into_iter()
        .find(|&(t, k)| k == Kind::Max && t > 0.0)
        .map(|(t, _)| t)
}

/// State \[1\]: the last interior minimum beyond the barrier, if any. None
/// also when the second state sits on the 90° stop.
pub fn open_minimum(p: &UnitParams) -> Option<f64> {
    let b = barrier(p)?;
    stationary_points(p)
        .into_iter()
        .rev()
        .find(|&(t, k)| k == Kind::Min && t > b)
        .map(|(t, _)| t)
}

/// Effective modulus of State \[1\] over State \[0\]: the ratio of
/// d²U/dΔ² at the two minima, Δ = 2 Lx sin θa the unit's extension. At a
/// minimum dU/dθa = 0, so d²U/dΔ² = (d²U/dθa²) / (dΔ/dθa)². The unit's
/// length and cross-section cancel in the ratio. None when the unit is not
/// bistable or State \[1\] is on the stop.
pub fn stiffness_ratio(p: &UnitParams) -> Option<f64> {
    if !is_bistable(p) {
        return None;
    }
    let t1 = open_minimum(p)?;
    let k0 = d2energy(p, 0.0) / (2.0 * p.lx_m).powi(2);
    let k1 = d2energy(p, t1) / (2.0 * p.lx_m * t1.cos()).powi(2);
    Some(k1 / k0)
}

/// A length parameter that the study sweeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Param {
    /// Hinge (slit) length Lc; swept 0.1 to 0.7 mm.
    Lc,
    /// Hinge width Lt; swept 0.3 to 1.5 mm.
    Lt,
}

impl Param {
    /// The study's sweep range (m).
    pub fn sweep(self) -> (f64, f64) {
        match self {
            Param::Lc => (0.1e-3, 0.7e-3),
            Param::Lt => (0.3e-3, 1.5e-3),
        }
    }

    /// `p` with this parameter set to `value` (m).
    pub fn set(self, p: &UnitParams, value: f64) -> UnitParams {
        let mut q = *p;
        match self {
            Param::Lc => q.lc_m = value,
            Param::Lt => q.lt_m = value,
        }
        q
    }
}

/// Points scanned over a sweep to bracket the first change of bistability.
const SCAN: usize = 60;

/// The first value of `param` in `[lo, hi]` where bistability changes,
/// found by a scan and bisection to f64 resolution. None when the unit is
/// bistable (or not) over the whole range.
pub fn critical(p: &UnitParams, param: Param, lo: f64, hi: f64) -> Option<f64> {
    let at = |v: f64| is_bistable(&param.set(p, v));
    let mut a = lo;
    let mut ba = at(a);
    for i in 1..=SCAN {
        let b = lo + (hi - lo) * i as f64 / SCAN as f64;
        if at(b) != ba {
            let mut lo = a;
            let mut hi = b;
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if m <= lo || m >= hi {
                    break;
                }
                if at(m) == ba {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            return Some(0.5 * (lo + hi));
        }
        a = b;
        ba = at(b);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::unit::energy::energy;

    #[test]
    fn study_unit_has_closed_barrier_and_open_states() {
        let p = UnitParams::default();
        let sp = stationary_points(&p);
        assert_eq!(sp.len(), 3, "{sp:?}");
        assert_eq!(sp[0], (0.0, Kind::Min));
        assert_eq!(sp[1].1, Kind::Max);
        assert_eq!(sp[2].1, Kind::Min);
        assert!(sp[1].0 > 0.0 && sp[1].0 < sp[2].0 && sp[2].0 < FRAC_PI_2);
        assert!(is_bistable(&p));
    }

    #[test]
    fn stationary_points_are_refined_beyond_the_grid() {
        let p = UnitParams::default();
        let h = FRAC_PI_2 / GRID as f64;
        for (t, _) in stationary_points(&p).into_iter().skip(1) {
            // The slope vanishes to far better than one grid step implies.
            let grid_slope = d2energy(&p, t).abs() * h;
            assert!(denergy(&p, t).abs() < 1e-9 * grid_slope, "{t}");
            // And the energy is extremal against neighbours much closer
            // than the grid.
            let e = energy(&p, t).total;
            let d = 1e-3 * h;
            let (l, r) = (energy(&p, t - d).total, energy(&p, t + d).total);
            assert!((e - l) * (e - r) > 0.0);
        }
    }

    #[test]
    fn open_state_is_stiffer() {
        let r = stiffness_ratio(&UnitParams::default()).unwrap();
        assert!(r > 1.0, "{r}");
    }

    #[test]
    fn critical_values_lie_inside_the_sweeps_and_separate_behaviour() {
        let p = UnitParams::default();
        for param in [Param::Lc, Param::Lt] {
            let (lo, hi) = param.sweep();
            let c = critical(&p, param, lo, hi).expect("a change within the sweep");
            assert!(c > lo && c < hi);
            let below = is_bistable(&param.set(&p, c * (1.0 - 1e-6)));
            let above = is_bistable(&param.set(&p, c * (1.0 + 1e-6)));
            assert_ne!(below, above, "{param:?} at {c}");
        }
        // Longer slits soften the hinges: bistability appears with Lc.
        let c = critical(&p, Param::Lc, 0.1e-3, 0.7e-3).unwrap();
        assert!(is_bistable(&Param::Lc.set(&p, c * 1.01)));
        // Wider hinges stiffen them: bistability disappears with Lt.
        let c = critical(&p, Param::Lt, 0.3e-3, 1.5e-3).unwrap();
        assert!(!is_bistable(&Param::Lt.set(&p, c * 1.01)));
    }

    #[test]
    fn critical_does_not_depend_on_the_modulus() {
        // Every term of U_total is proportional to E.
        let a = critical(&UnitParams::with_modulus(0.2e6), Param::Lt, 0.3e-3, 1.5e-3).unwrap();
        let b = critical(&UnitParams::with_modulus(5e6), Param::Lt, 0.3e-3, 1.5e-3).unwrap();
        assert!((a - b).abs() < 1e-12);
    }

    #[test]
    fn monostable_unit_has_no_barrier() {
        let p = Param::Lt.set(&UnitParams::default(), 1.5e-3);
        assert!(!is_bistable(&p));
        assert_eq!(barrier(&p), None);
        assert_eq!(stiffness_ratio(&p), None);
    }
}
