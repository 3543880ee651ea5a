//! Each integrator's convergence order, measured on the unit's own equation
//! (no world, no recorded field): the final-state error against the same
//! method at a tiny step, for a sequence of steps, and the slope of its
//! logarithm against the step's.

use serde::Serialize;

use crate::integrate::{Integrator, Method};
use crate::robot::unit::dynamics::{simulate, UnitState};
use crate::robot::unit::Unit;

use super::compare::slope;

/// The measured order of one method on one problem.
#[derive(Debug, Clone, Serialize)]
pub struct Order {
    /// The method.
    pub integrator: &'static str,
    /// The method's nominal order.
    pub nominal: u32,
    /// The problem.
    pub problem: &'static str,
    /// (step s, error of θa at the end, rad) per step; infinite where the
    /// method refused the step (RK4 beyond its stability limit).
    pub points: Vec<(f64, f64)>,
    /// Least-squares slope of log error against log step.
    pub slope: Option<f64>,
}

/// A problem: the unit from rest at θa = 0 under a body field `field(t)`
/// over `t_end` seconds.
struct Problem {
    name: &'static str,
    t_end: f64,
    field: fn(f64) -> [f64; 2],
}

/// A smooth drive that never snaps: By = 5 mT (1.5 − cos 2π 5t), 0.4 s.
/// The unit wobbles inside State \[0\] off both end stops (θa > 0 from the
/// first instant), so nothing limits the order but the method. The 2.5 mT
/// at t = 0 keeps it off the closed stop: without it the closed unit,
/// underdamped about State \[0\], rings back onto the stop, whose kink
/// takes RK4 down to about third order.
fn smooth(t: f64) -> [f64; 2] {
    [0.0, 0.005 * (1.5 - (std::f64::consts::TAU * 5.0 * t).cos())]
}

/// The switching ramp of demonstration 1, By 0 → 30 mT in 0.75 s, through
/// the snap to State \[1\] (a fast transient, events located by bisection).
fn snap(t: f64) -> [f64; 2] {
    [0.0, 0.030 * (t / 0.75).min(1.0)]
}

const PROBLEMS: [Problem; 2] = [
    Problem {
        name: "smooth: By = 5 mT (1.5 - cos 2 pi 5 t), 0.4 s",
        t_end: 0.4,
        field: smooth,
    },
    Problem {
        name: "snap: By ramp 0 -> 30 mT in 0.75 s, 1 s",
        t_end: 1.0,
        field: snap,
    },
];

/// Measures every method on every problem at steps `dts` (s), each against
/// the same method at `reference_dt`.
pub fn measure(dts: &[f64], reference_dt: f64) -> Vec<Order> {
    let unit = Unit::ys();
    let methods = [
        Integrator::Rk4,
        Integrator::Sdirk2(crate::integrate::Sdirk2::default()),
    ];
    let mut out = Vec::new();
    for problem in &PROBLEMS {
        for method in methods {
            let end = |dt: f64| {
                simulate(
                    &unit,
                    &method,
                    UnitState::at_rest(0.0),
                    problem.t_end,
                    dt,
                    problem.field,
                )
                .ok()
                .and_then(|t| t.samples.last().map(|s| s.state.theta_a))
            };
            let Some(reference) = end(reference_dt) else {
                continue;
            };
            let points: Vec<(f64, f64)> = dts
                .iter()
                .map(|&dt| (dt, end(dt).map_or(f64::INFINITY, |v| (v - reference).abs())))
                .collect();
            out.push(Order {
                integrator: method.name(),
                nominal: method.order(),
                problem: problem.name,
                slope: slope(&points),
                points,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_converges_faster_than_sdirk2_on_the_smooth_drive() {
        let orders = measure(&[1.6e-3, 8e-4, 4e-4], 5e-5);
        let smooth_of = |name: &str| {
            orders
                .iter()
                .find(|o| o.integrator == name && o.problem.starts_with("smooth"))
                .and_then(|o| o.slope)
                .unwrap()
        };
        let (rk4, sdirk2) = (smooth_of("rk4"), smooth_of("sdirk2"));
        // SDIRK2 within half an order of 2; RK4 at least 3.5 (its largest
        // steps sit near its stability limit, where the error falls faster
        // than the asymptotic h^4).
        assert!(rk4 > 3.5, "rk4 slope {rk4}");
        assert!((sdirk2 - 2.0).abs() < 0.5, "sdirk2 slope {sdirk2}");
    }
}
