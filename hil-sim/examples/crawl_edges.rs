//! How the crawl depends on the edges of its square waves.
//!
//! Runs the `crawl` scene's world under ±10 mT By + Bz square waves at
//! 2 Hz, each passed through a slew limiter, and prints the advance per
//! period (measured between 1 s and 4 s) for several slew rates, including
//! ones where the two axes slew at different rates. Two gaits (Bz in phase
//! with By, as the study drives it, and Bz a quarter period early) and two
//! sheets (the scene's, with its in-plane inertia, and a massless one). The
//! table is in docs/robot-model.md section 8.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example crawl_edges
//! ```

use helmsman_sim::robot::world::World;
use helmsman_sim::scenes;

/// A ±`a` square wave of frequency `f` Hz, high first, `phase` turns early.
fn square(t: f64, a: f64, f: f64, phase: f64) -> f64 {
    if (t * f + phase).rem_euclid(1.0) < 0.5 {
        a
    } else {
        -a
    }
}

fn main() -> anyhow::Result<()> {
    let dt = 1e-4;
    let rates = [
        (f64::INFINITY, f64::INFINITY),
        (2000.0, 2000.0),
        (1000.0, 1000.0),
        (500.0, 500.0),
        (500.0, 400.0),
        (400.0, 500.0),
        (250.0, 250.0),
        (500.0, 250.0),
    ];
    println!("slew By (mT/s) | slew Bz (mT/s) | in phase, inertia | quarter, inertia | in phase, massless | quarter, massless");
    for (rate_y, rate_z) in rates {
        print!("{rate_y:>14} | {rate_z:>14}");
        for inertia in [true, false] {
            for phase in [0.0, 0.25] {
                let mut scene = scenes::load("crawl")?;
                scene.friction.inertia = inertia;
                let mut world = World::from_scene(&scene)?;
                let (mut by, mut bz) = (0.0f64, 0.0f64);
                let mut y_at_1s = 0.0;
                for k in 0..(4.0 / dt) as usize {
                    let t = k as f64 * dt;
                    let (ty, tz) = (square(t, 10.0, 2.0, 0.0), square(t, 10.0, 2.0, phase));
                    by += (ty - by).clamp(-rate_y * dt, rate_y * dt);
                    bz += (tz - bz).clamp(-rate_z * dt, rate_z * dt);
                    let b = [0.0, by * 1e-3, bz * 1e-3];
                    world.step(dt, &|_| b)?;
                    if k + 1 == (1.0 / dt) as usize {
                        y_at_1s = world.sample().modules[0].y_m;
                    }
                }
                let advance = (world.sample().modules[0].y_m - y_at_1s) * 1e3 / 6.0;
                print!(" | {advance:>8.3}");
            }
        }
        println!();
    }
    Ok(())
}
