//! The firmware path and the device core alone over one scene's example
//! script, best of several runs: a quicker measure than `hil-sim bench`
//! for a change to the device's tick, and a loop for a profiler to sample.
//! Prints a checksum of the coil currents, which a change that keeps the
//! device's outputs bit for bit leaves unchanged.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example device_tick [SCENE] [RUNS]
//! perf record target/release/examples/device_tick l-path 100
//! ```

use helmsman_sim::bench::suite;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let scene = args.next().unwrap_or_else(|| "l-path".into());
    let runs: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(20);
    let segments = suite::program(&scene)?;
    let (mut path_ns, mut core_ns) = (f64::INFINITY, f64::INFINITY);
    let mut checksum = 0.0;
    for _ in 0..runs.max(1) {
        let log = suite::record(&segments)?;
        let ticks = log.currents.len() as f64;
        path_ns = path_ns.min(log.cpu_s / ticks * 1e9);
        core_ns = core_ns.min(log.device_cpu_s / ticks * 1e9);
        checksum = log.currents.iter().flatten().sum::<f64>();
    }
    println!(
        "{scene}: firmware path {path_ns:.1} ns per tick, the device core alone {core_ns:.1} ns \
         (best of {runs}; checksum of the currents {checksum:e})"
    );
    Ok(())
}
