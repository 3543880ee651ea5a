//! Switching fields: the field along a fixed body direction that snaps the
//! unit from one state to the other.
//!
//! Under a field B along the unit vector `dir`, the generalised force is
//! B q(θa) with q = Q(θa, dir), and the potential is
//! G(θa) = U_total(θa) − B w(θa), w = m_net(θa) · dir (since q = dw/dθa).
//!
//! - **Quasi-static** (a slow ramp): the equilibria satisfy U'(θa) = B q(θa),
//!   i.e. B = U'/q along the branch. Starting from State \[0\] at B = 0 the
//!   branch ends in a fold where B(θa) = U'/q is largest between θa = 0 and
//!   the zero-field barrier: that maximum is the forward field. Back from
//!   State \[1\] the fold is the most negative U'/q between the barrier and
//!   State \[1\].
//! - **Step** (a field switched on at once, no damping): an undamped unit
//!   starting at rest passes the barrier of G exactly when G stays below its
//!   starting value on the way, so the forward step field is the largest
//!   (U(θa) − U(0)) / (w(θa) − w(0)) up to the zero-field barrier (beyond
//!   the field's own barrier G only falls). Damping raises a step's
//!   threshold towards the quasi-static one, so these are lower bounds.

use std::f64::consts::FRAC_PI_2;

use super::energy::{denergy, energy};
use super::landscape::{barrier, open_minimum, GRID};
use super::solve::maximise;
use super::Unit;

/// Switching field magnitudes along one body direction (T).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Thresholds {
    /// Field along +dir that switches State \[0\] → \[1\].
    pub forward_t: f64,
    /// Field along −dir (magnitude) that switches State \[1\] → \[0\].
    pub back_t: f64,
}

/// Why no switching field exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NoThreshold {
    /// The unit has no barrier at zero field: one state only.
    #[error("the unit is not bistable")]
    NotBistable,
    /// State \[1\] rests on the 90° stop, where this model has no fold.
    #[error("State [1] rests on the 90 degree stop")]
    OpenOnStop,
    /// A field along this direction does not push the unit open over the
    /// whole way (for example a body-Y field on an XS unit).
    #[error("a field along this direction does not drive the tilt angle")]
    NotDriven,
}

fn q(unit: &Unit, t: f64, dir: [f64; 2]) -> f64 {
    unit.magnetic_force(t, dir)
}

fn w(unit: &Unit, t: f64, dir: [f64; 2]) -> f64 {
    let n = unit.net_moment(t);
    n[0] * dir[0] + n[1] * dir[1]
}

/// The states and barrier the thresholds work between, checking that the
/// field drives θa the same way all along (q > 0 inside the range).
fn span(unit: &Unit, dir: [f64; 2]) -> Result<(f64, f64), NoThreshold> {
    let b = barrier(&unit.params).ok_or(NoThreshold::NotBistable)?;
    let t1 = open_minimum(&unit.params).ok_or(NoThreshold::OpenOnStop)?;
    let h = FRAC_PI_2 / GRID as f64;
    let mut t = 0.0;
    while t <= t1 {
        if q(unit, t, dir) <= 0.0 {
            return Err(NoThreshold::NotDriven);
        }
        t += h;
    }
    Ok((b, t1))
}

/// Quasi-static switching fields along body direction `dir` (unit vector).
pub fn quasi_static(unit: &Unit, dir: [f64; 2]) -> Result<Thresholds, NoThreshold> {
    let (b, t1) = span(unit, dir)?;
    let p = &unit.params;
    let ratio = |t: f64| denergy(p, t) / q(unit, t, dir);
    let (_, fwd) = maximise(ratio, 0.0, b, GRID);
    let (_, back) = maximise(|t| -ratio(t), b, t1, GRID);
    Ok(Thresholds {
        forward_t: fwd,
        back_t: back,
    })
}

/// Step switching fields along `dir` for an undamped unit starting at rest
/// in each state: the lowest fields that can switch it at all.
pub fn step(unit: &Unit, dir: [f64; 2]) -> Result<Thresholds, NoThreshold> {
    let (b, t1) = span(unit, dir)?;
    let p = &unit.params;
    let (u0, w0) = (energy(p, 0.0).total, w(unit, 0.0, dir));
    let (u1, w1) = (energy(p, t1).total, w(unit, t1, dir));
    // Start just off each state: the quotient is 0/0 there and tends to 0.
    let eps = 1e-9;
    let fwd = |t: f64| (energy(p, t).total - u0) / (w(unit, t, dir) - w0);
    let back = |t: f64| (energy(p, t).total - u1) / (w1 - w(unit, t, dir));
    let (_, f) = maximise(fwd, eps, b, GRID);
    let (_, k) = maximise(back, b, t1 - eps, GRID);
    Ok(Thresholds {
        forward_t: f,
        back_t: k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xs_along_x_mirrors_ys_along_y() {
        let ys = quasi_static(&Unit::ys(), [0.0, 1.0]).unwrap();
        let xs = quasi_static(&Unit::xs(), [1.0, 0.0]).unwrap();
        assert!((ys.forward_t - xs.forward_t).abs() < 1e-12);
        assert!((ys.back_t - xs.back_t).abs() < 1e-12);
    }

    #[test]
    fn a_field_that_does_not_drive_the_angle_has_no_threshold() {
        assert_eq!(
            quasi_static(&Unit::xs(), [0.0, 1.0]),
            Err(NoThreshold::NotDriven)
        );
        // Along −Y the YS unit is pushed shut, never open.
        assert_eq!(
            quasi_static(&Unit::ys(), [0.0, -1.0]),
            Err(NoThreshold::NotDriven)
        );
    }

    #[test]
    fn forward_fold_is_an_equilibrium_that_merges() {
        // At the forward field the closed-side equilibrium and the barrier
        // of G meet: just below it G' has a root before the zero-field
        // barrier, just above it G' < 0 all the way there.
        let u = Unit::ys();
        let f = quasi_static(&u, [0.0, 1.0]).unwrap().forward_t;
        let b = u.barrier().unwrap();
        let slope = |bf: f64, t: f64| u.denergy(t) - u.magnetic_force(t, [0.0, bf]);
        let grid = |bf: f64| (1..=2000).map(move |i| slope(bf, b * i as f64 / 2000.0));
        assert!(grid(f * (1.0 - 1e-4)).any(|g| g > 0.0));
        assert!(grid(f * (1.0 + 1e-4)).all(|g| g < 0.0));
    }

    #[test]
    fn monostable_unit_has_no_threshold() {
        let mut u = Unit::ys();
        u.params.lt_m = 1.5e-3;
        assert_eq!(quasi_static(&u, [0.0, 1.0]), Err(NoThreshold::NotBistable));
    }
}
