//! The unit's damping and modulus together, against the switching fields
//! and the study's in-phase crawl through a slew-limited rig.
//!
//! For each modulus (a fraction of the calibrated one) and damping ratio
//! (about State [1], as `UnitParams::with_damping_ratio` takes it), the
//! YS unit alone under the switching scene's ramps (0 → +30 mT and from
//! State [1] 0 → −25 mT, the y coil's limit, at 40 mT/s, then held) and
//! under ±24 mT and ±10 mT steps slewed at 500 mT/s (held 1 s); then the
//! crawl scene's world under the in-phase ±10 mT By + Bz square waves at
//! 2 Hz with ideal steps and slewed at 500 mT/s on both axes, and at
//! 500/400 mT/s (Bz slower). The advance per period is taken between 1 s
//! and 4 s. The table is in docs/robot-model.md section 8.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example damping_modulus
//! ```

use helmsman_sim::integrate::Sdirk2;
use helmsman_sim::robot::unit::dynamics::{simulate, UnitState};
use helmsman_sim::robot::unit::params::DEFAULT_E_PA;
use helmsman_sim::robot::unit::{Magnetisation, Unit, UnitParams};
use helmsman_sim::robot::world::World;
use helmsman_sim::scenes;

/// A ±`a` square wave of 2 Hz, high first.
fn square(t: f64, a: f64) -> f64 {
    if (t * 2.0).rem_euclid(1.0) < 0.5 {
        a
    } else {
        -a
    }
}

/// The YS unit at `e` of the calibrated modulus and damping ratio `zeta`.
fn unit(e: f64, zeta: f64) -> Unit {
    Unit {
        params: UnitParams::with_modulus(DEFAULT_E_PA * e).with_damping_ratio(zeta),
        magnetisation: Magnetisation::ys(),
    }
}

/// When (s) the unit at rest at `start` first snaps under the body-Y
/// field `by(t)` (mT) within `t_end` s.
fn snap_time(u: &Unit, start: f64, t_end: f64, by: impl Fn(f64) -> f64) -> Option<f64> {
    let at_rest = UnitState::at_rest(start);
    let trace = simulate(u, &Sdirk2::default(), at_rest, t_end, 1e-4, |t| {
        [0.0, by(t) * 1e-3]
    })
    .ok()?;
    trace.snaps.first().map(|(t, _)| *t)
}

/// The crawl scene's robot at `e` and `zeta` under in-phase square waves
/// whose By and Bz edges are slewed at `slew_y` and `slew_z` mT/s: the
/// advance per period (mm) toward +Y.
fn crawl(e: f64, zeta: f64, slew_y: f64, slew_z: f64) -> anyhow::Result<f64> {
    let dt = 1e-4;
    let mut scene = scenes::load("crawl")?;
    scene.robot[0].unit.e_mpa = Some(DEFAULT_E_PA * e * 1e-6);
    let mut world = World::from_scene(&scene)?;
    let m = &mut world.modules[0];
    m.unit.params = m.unit.params.with_damping_ratio(zeta);
    let (mut by, mut bz, mut y_at_1s) = (0.0f64, 0.0f64, 0.0);
    for k in 0..(4.0 / dt) as usize {
        let target = square(k as f64 * dt, 10.0);
        by += (target - by).clamp(-slew_y * dt, slew_y * dt);
        bz += (target - bz).clamp(-slew_z * dt, slew_z * dt);
        let b = [0.0, by * 1e-3, bz * 1e-3];
        world.step(dt, &|_| b)?;
        if k + 1 == (1.0 / dt) as usize {
            y_at_1s = world.sample().modules[0].y_m;
        }
    }
    Ok((world.sample().modules[0].y_m - y_at_1s) * 1e3 / 6.0)
}

fn main() -> anyhow::Result<()> {
    println!(
        "| E / calibrated | ζ | forward ramp (mT) | back ramp | +24 / −24 mT step snaps after (s) \
         | ±10 mT step snaps | in phase, ideal (mm/period) | 500 mT/s | 500/400 mT/s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for e in [1.0, 0.8, 0.7] {
        for zeta in [1.0, 10.0, 28.0] {
            let u = unit(e, zeta);
            let open = u
                .open_angle()
                .ok_or_else(|| anyhow::anyhow!("no State [1]"))?;
            let up = snap_time(&u, 0.0, 1.25, |t| (40.0 * t).min(30.0));
            let down = snap_time(&u, open, 1.5, |t| -(40.0 * t).min(25.0));
            let forward = up.map_or("none".into(), |t| format!("+{:.1}", 40.0 * t));
            let back = match down {
                None => "none within 0.9 s at −25 mT".into(),
                Some(t) if 40.0 * t < 25.0 => format!("−{:.1}", 40.0 * t),
                Some(t) => format!("−25, {:.0} ms into the hold", (t - 0.625) * 1e3),
            };
            let step = |start: f64, b: f64| {
                snap_time(&u, start, 1.0, move |t| {
                    (500.0 * t).min(b.abs()).copysign(b)
                })
            };
            let show = |t: Option<f64>| t.map_or("none".into(), |t| format!("{t:.2}"));
            let ten = step(0.0, 10.0).is_some() || step(open, -10.0).is_some();
            println!(
                "| {e} | {zeta} | {forward} | {back} | {} / {} | {} | {:.2} | {:.2} | {:.2} |",
                show(step(0.0, 24.0)),
                show(step(open, -24.0)),
                if ten { "yes" } else { "no" },
                crawl(e, zeta, f64::INFINITY, f64::INFINITY)?,
                crawl(e, zeta, 500.0, 500.0)?,
                crawl(e, zeta, 500.0, 400.0)?,
            );
        }
    }
    Ok(())
}
