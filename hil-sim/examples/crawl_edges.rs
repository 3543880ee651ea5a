//! How the crawl depends on the edges of its square waves.
//!
//! Runs the `crawl` scene's world under ±10 mT By + Bz square waves at 2 Hz
//! in phase, each passed through a slew limiter, and prints the advance per
//! period (measured between 1 s and 4 s) for several slew rates, including
//! one where Bz ramps slower than By. The table is in docs/robot-model.md
//! section 8.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example crawl_edges
//! ```

use helmsman_sim::robot::world::World;
use helmsman_sim::scenes;

/// A ±`a` square wave of frequency `f` Hz, high first.
fn square(t: f64, a: f64, f: f64) -> f64 {
    if (t * f).rem_euclid(1.0) < 0.5 {
        a
    } else {
        -a
    }
}

fn main() -> anyhow::Result<()> {
    let scene = scenes::load("crawl")?;
    let dt = 1e-4;
    let rates = [
        (f64::INFINITY, f64::INFINITY),
        (2000.0, 2000.0),
        (1000.0, 1000.0),
        (500.0, 500.0),
        (250.0, 250.0),
        (500.0, 250.0),
    ];
    println!("slew By (mT/s) | slew Bz (mT/s) | advance (mm/period)");
    for (rate_y, rate_z) in rates {
        let mut world = World::from_scene(&scene)?;
        let (mut by, mut bz) = (0.0f64, 0.0f64);
        let mut y_at_1s = 0.0;
        for k in 0..(4.0 / dt) as usize {
            let target = square(k as f64 * dt, 10.0, 2.0);
            by += (target - by).clamp(-rate_y * dt, rate_y * dt);
            bz += (target - bz).clamp(-rate_z * dt, rate_z * dt);
            let b = [0.0, by * 1e-3, bz * 1e-3];
            world.step(dt, &|_| b)?;
            if k + 1 == (1.0 / dt) as usize {
                y_at_1s = world.sample().modules[0].y_m;
            }
        }
        let advance = (world.sample().modules[0].y_m - y_at_1s) * 1e3 / 6.0;
        println!("{rate_y:>14} | {rate_z:>14} | {advance:>8.3}");
    }
    Ok(())
}
