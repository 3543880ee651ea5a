//! The world path's fixed-step RK4 against the hand-written floor on one
//! scene of free units, best of several runs: a quicker measure than
//! `hil-sim bench` for a change to the world's step, and a loop for a
//! profiler to sample. Prints the end states' tilt angles, which a change
//! that keeps the trajectory leaves unchanged.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example world_floor [SCENE] [RUNS] [DT_S]
//! ```

use helmsman_sim::bench::{floor, replay, suite, Fidelity};
use helmsman_sim::integrate::Integrator;
use helmsman_sim::scene::{Fidelity as Level, FieldModel};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "switching".into());
    let runs: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10);
    let dt_s: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1e-4);
    let scene = helmsman_sim::scenes::load(&name)?;
    let log = suite::record(&suite::program(&name)?)?;
    let fidelity = Fidelity {
        fidelity: Level::Dynamic,
        integrator: Integrator::Rk4,
        dt_s,
        field_model: FieldModel::Uniform,
        adaptive: None,
    };
    let (mut world_rtf, mut floor_rtf) = (0.0f64, 0.0f64);
    let (mut world_end, mut floor_end) = (Vec::new(), Vec::new());
    for _ in 0..runs.max(1) {
        let w = replay::replay(&scene, &log, &fidelity)?;
        world_rtf = world_rtf.max(w.sim_s / w.cpu_s);
        world_end = w.end.modules.iter().map(|m| m.theta_a_rad).collect();
        let f = floor::run(&scene, &log, dt_s).ok_or_else(|| {
            anyhow::anyhow!("{}", floor::unsupported(&scene).unwrap_or("no floor"))
        })?;
        floor_rtf = floor_rtf.max(f.sim_s / f.cpu_s);
        floor_end = f.end.modules.iter().map(|m| m.theta_a_rad).collect();
    }
    println!(
        "{name} at {dt_s:e} s: world {world_rtf:.0}x, floor {floor_rtf:.0}x, the world takes {:.2}x \
         the floor's time (best of {runs}; end θa world {world_end:?}, floor {floor_end:?})",
        floor_rtf / world_rtf
    );
    Ok(())
}
