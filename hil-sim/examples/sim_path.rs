//! The simulator path (the firmware core, the coil plants and the world,
//! what `hil-sim run` and `serve` do) over one scene's example script at
//! the scene's own fidelity, best of several runs: a quicker measure than
//! `hil-sim bench` for a change anywhere on that path, and a loop for a
//! profiler to sample. Prints the end state, which a change that keeps the
//! trajectory leaves unchanged to the last bit.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example sim_path [SCENE] [RUNS]
//! valgrind --tool=callgrind target/release/examples/sim_path switching 1
//! ```

use helmsman_sim::bench::suite;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "switching".into());
    let runs: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(5);
    let scene = helmsman_sim::scenes::load(&name)?;
    let segments = suite::program(&name)?;
    let log = suite::record(&segments)?;
    let mut rtf = 0.0f64;
    let mut end = String::new();
    for _ in 0..runs.max(1) {
        let run = suite::simulator_run(&scene, &segments, &log)?;
        rtf = rtf.max(run.sim_s / run.cpu_s);
        end = run
            .end
            .modules
            .iter()
            .map(|m| {
                format!(
                    "θa {:e}, x {:e}, y {:e}, ψ {:e}",
                    m.theta_a_rad, m.x_m, m.y_m, m.psi_rad
                )
            })
            .collect::<Vec<_>>()
            .join("; ");
    }
    println!(
        "{name}: simulator path {rtf:.0}x real time (best of {runs}, CPU time; {:.1} s simulated); \
         end {end}",
        log.duration_s()
    );
    Ok(())
}
