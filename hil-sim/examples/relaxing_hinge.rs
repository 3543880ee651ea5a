//! A relaxing hinge on the unit alone: beside the elastic torque, a spring
//! `k_m` in series with a dashpot (relaxation time `τ = c_m / k_m`), the
//! standard linear solid of foams and elastomers. The branch's torque
//! `−k_m (θa − θd)` enters the unit's equation as its external generalised
//! force, and the dashpot's angle follows `θd' = (θa − θd) / τ`; the three
//! states are stepped by classical RK4 at 2 µs.
//!
//! For each `k_m` (a multiple of the closed unit's curvature U''(0)) and
//! `τ`, it prints what the study's demonstrations ask of the unit:
//! - the share of the closing stroke left when By crosses zero on a falling
//!   edge of the in-phase gait's ±10 mT square wave (2 Hz, slewed at
//!   500 mT/s): the in-phase crawl through the rig needs the unit to close
//!   after Bz has changed sign, so more than half;
//! - the fields at which the switching scene's ramps switch (0 → +30 mT and
//!   from State [1] 0 → −25 mT, 40 mT/s, then held);
//! - the largest kinetic energy of the snap under a +24 mT step slewed at
//!   500 mT/s, against the unit without the branch (the push lives on it);
//! - whether ±10 mT steps switch either state.
//!
//! The table is in docs/robot-model.md section 8.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example relaxing_hinge
//! ```

use helmsman_sim::robot::unit::dynamics::{acceleration, UnitState};
use helmsman_sim::robot::unit::Unit;

/// The series branch: its spring (N m/rad) and relaxation time (s).
#[derive(Clone, Copy)]
struct Branch {
    k: f64,
    tau: f64,
}

/// Steps (θa, ω, θd) from rest at `theta0` under the body-Y field `by(t)`
/// (mT) for `t_end` s, handing `(t, θa, ω, By)` to `observe` every 10 µs.
fn run(
    u: &Unit,
    branch: Branch,
    theta0: f64,
    t_end: f64,
    by: &dyn Fn(f64) -> f64,
    observe: &mut dyn FnMut(f64, f64, f64, f64),
) {
    let dt = 2e-6;
    let rates = |t: f64, x: [f64; 3]| -> [f64; 3] {
        let state = UnitState {
            theta_a: x[0],
            omega: x[1],
        };
        let q_branch = -branch.k * (x[0] - x[2]);
        let a = acceleration(u, state, [0.0, by(t) * 1e-3], q_branch);
        [x[1], a, (x[0] - x[2]) / branch.tau]
    };
    let add = |x: [f64; 3], k: [f64; 3], h: f64| [0, 1, 2].map(|j| x[j] + h * k[j]);
    let (mut x, mut t) = ([theta0, 0.0, theta0], 0.0);
    for i in 0..(t_end / dt) as usize {
        let k1 = rates(t, x);
        let k2 = rates(t + 0.5 * dt, add(x, k1, 0.5 * dt));
        let k3 = rates(t + 0.5 * dt, add(x, k2, 0.5 * dt));
        let k4 = rates(t + dt, add(x, k3, dt));
        x = [0, 1, 2].map(|j| x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]));
        t += dt;
        if i % 5 == 4 {
            observe(t, x[0], x[1], by(t));
        }
    }
}

/// The in-phase gait's By: ±10 mT at 2 Hz, high first, each edge a 40 ms
/// ramp (500 mT/s) from the start of its half period.
fn slewed_square(t: f64) -> f64 {
    let phase = (t * 2.0).rem_euclid(1.0);
    let sign = if phase < 0.5 { 1.0 } else { -1.0 };
    let into = (phase % 0.5) * 0.5;
    sign * if into < 0.04 {
        -10.0 + 500.0 * into
    } else {
        10.0
    }
}

fn main() -> anyhow::Result<()> {
    let u = Unit::ys();
    let none = || anyhow::anyhow!("the default unit is not bistable");
    let (open, barrier) = (
        u.open_angle().ok_or_else(none)?,
        u.barrier().ok_or_else(none)?,
    );
    let k_closed = u.d2energy(0.0);
    println!(
        "| k_m / U''(0) | τ (ms) | closing stroke left at By = 0 | forward ramp (mT) | back ramp \
         | snap's kinetic energy | ±10 mT steps switch |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut plain_energy = None;
    for (ratio, tau) in [
        (0.0, 0.01),
        (0.5, 0.01),
        (0.5, 0.03),
        (0.5, 0.06),
        (1.0, 0.03),
        (2.0, 0.03),
        (2.0, 0.06),
    ] {
        let branch = Branch {
            k: ratio * k_closed,
            tau,
        };
        // The falling edge at 1.25 s, after two periods from rest.
        let (mut high, mut low, mut at_zero, mut last) = (f64::MIN, f64::MAX, f64::NAN, 10.0);
        run(
            &u,
            branch,
            0.0,
            1.5,
            &slewed_square,
            &mut |t, theta, _, by| {
                if t > 1.0 {
                    (high, low) = (high.max(theta), low.min(theta));
                    if t > 1.25 && last > 0.0 && by <= 0.0 {
                        at_zero = theta;
                    }
                    last = by;
                }
            },
        );
        let left = (at_zero - low) / (high - low);
        let mut forward = None;
        run(
            &u,
            branch,
            0.0,
            1.2,
            &|t| (40.0 * t).min(30.0),
            &mut |t, theta, _, by| {
                if forward.is_none() && theta > barrier {
                    forward = Some((t, by));
                }
            },
        );
        let mut back = None;
        run(
            &u,
            branch,
            open,
            1.5,
            &|t| -(40.0 * t).min(25.0),
            &mut |t, theta, _, by| {
                if back.is_none() && theta < barrier {
                    back = Some((t, by));
                }
            },
        );
        let mut energy = 0.0f64;
        run(
            &u,
            branch,
            0.0,
            0.3,
            &|t| (500.0 * t).min(24.0),
            &mut |_, theta, w, _| {
                energy = energy.max(0.5 * u.params.tilt_inertia(theta.cos()) * w * w);
            },
        );
        let plain = *plain_energy.get_or_insert(energy);
        let mut ten = false;
        run(
            &u,
            branch,
            0.0,
            0.5,
            &|t| (500.0 * t).min(10.0),
            &mut |_, theta, _, _| ten |= theta > barrier,
        );
        run(
            &u,
            branch,
            open,
            0.5,
            &|t| -(500.0 * t).min(10.0),
            &mut |_, theta, _, _| ten |= theta < barrier,
        );
        let forward = forward.map_or("none".into(), |(_, b)| format!("+{b:.1}"));
        let back = match back {
            None => "none within 0.9 s at −25 mT".into(),
            Some((t, b)) if t < 0.625 => format!("−{:.1}", -b),
            Some((t, _)) => format!("−25, {:.0} ms into the hold", (t - 0.625) * 1e3),
        };
        println!(
            "| {ratio} | {:.0} | {left:.2} | {forward} | {back} | {:.2} of the plain unit's | {} |",
            tau * 1e3,
            energy / plain,
            if ten { "yes" } else { "no" }
        );
    }
    Ok(())
}
