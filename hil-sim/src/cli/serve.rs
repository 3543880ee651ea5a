//! `hil-sim serve`: the simulated rig behind a pseudo-terminal (or TCP), in
//! real time.

use std::io::{BufRead as _, Write as _};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use helmsman_protocol::MAX_FRAME_LEN;

use crate::sim::Simulator;
use crate::transport::{pty::Pty, tcp::Tcp, Link, Read};

/// Arguments of `hil-sim serve`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene: a built-in name (`hil-sim scenes` lists them) or a TOML file.
    /// Without it, the default rig with no robot.
    #[arg(long)]
    pub scene: Option<String>,
    /// Serve on this TCP address (e.g. 127.0.0.1:7000) instead of a pseudo-terminal.
    #[arg(long, value_name = "ADDR")]
    pub tcp: Option<String>,
    /// Write coils.csv, trajectory.csv, switches.csv and the plots here on
    /// exit.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Runs `hil-sim serve` until its standard input reaches end of file, or
/// SIGINT / SIGTERM.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = crate::scenes::load(args.scene.as_deref().unwrap_or("coil-only"))?;
    let mut sim = Simulator::new(&scene)?;
    let mut link: Box<dyn Link> = match &args.tcp {
        Some(addr) => {
            Box::new(Tcp::bind(addr).with_context(|| format!("cannot listen on {addr}"))?)
        }
        None => Box::new(Pty::open().context("cannot open a pseudo-terminal")?),
    };
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    {
        // End of standard input is the portable "stop" of a child process.
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines() {
                if line.is_err() {
                    break;
                }
            }
            stop.store(true, Ordering::SeqCst);
        });
    }
    let what = if args.tcp.is_some() { "tcp" } else { "serial" };
    println!("{what}: {}", link.address());
    println!("scene: {}", scene.name);
    std::io::stdout().flush()?;

    serve(&mut sim, link.as_mut(), &stop)?;

    if let Some(dir) = &args.out {
        let written = crate::output::write(dir, sim.records(), sim.tick_hz(), sim.world())?;
        for p in written {
            println!("wrote {}", p.display());
        }
        super::run::print_switches(&sim);
    }
    Ok(())
}

/// Most simulated time the loop runs behind the wall clock before it lets
/// the clock slip, s. Catching up a longer lag in a burst would let the
/// device see a silent link: its ticks would race past the host's
/// heartbeats, which arrive in wall time.
pub const MAX_LAG_S: f64 = 0.05;

/// The real-time loop: the rig's tick count follows the wall clock; bytes
/// are delivered at the tick they arrive and replies sent as they are made.
/// When the simulation cannot keep up (a robot model at a snap, a loaded
/// machine), simulated time slips behind the wall clock instead of racing
/// to catch up, and the total slip is reported at the end.
fn serve(sim: &mut Simulator, link: &mut dyn Link, stop: &AtomicBool) -> anyhow::Result<()> {
    let tick_hz = f64::from(sim.tick_hz());
    let max_lag = (MAX_LAG_S * tick_hz) as u64;
    let start = Instant::now();
    let mut slipped = 0u64;
    let mut rx = [0u8; 4096];
    let mut tx = [0u8; MAX_FRAME_LEN];
    let mut reported = false;
    while !stop.load(Ordering::SeqCst) {
        let mut idle = true;
        // Drain what has arrived.
        while let Read::Data(n) = link.read(&mut rx)? {
            sim.receive(&rx[..n]);
            idle = false;
        }
        let mut target = ((start.elapsed().as_secs_f64() * tick_hz) as u64).saturating_sub(slipped);
        if target > sim.tick() + max_lag {
            slipped += target - sim.tick() - max_lag;
            target = sim.tick() + max_lag;
        }
        // At most 10 ms of simulated time per pass, so bytes that arrive
        // while catching up are still delivered close to their tick.
        let ticks = target
            .saturating_sub(sim.tick())
            .min((tick_hz / 100.0) as u64);
        for _ in 0..ticks {
            // The world is read only through the records, which bring it
            // up to date at every sample: it steps as in an offline run.
            sim.advance_batched(1);
            // Send after every tick: the device keeps only its newest
            // unsent telemetry sample, so a pass of many ticks would
            // overwrite samples before they leave.
            while let Some(n) = sim.pop_tx(&mut tx) {
                link.write(&tx[..n])?;
                idle = false;
            }
        }
        if let (Some(e), false) = (sim.world_error(), reported) {
            eprintln!("hil-sim: the robot model stopped (the rig goes on without it): {e}");
            reported = true;
        }
        while let Some(n) = sim.pop_tx(&mut tx) {
            link.write(&tx[..n])?;
            idle = false;
        }
        if idle && target <= sim.tick() {
            std::thread::sleep(Duration::from_micros(500));
        }
    }
    if slipped > 0 {
        eprintln!(
            "hil-sim: simulated time slipped {:.0} ms behind the wall clock (the simulation could not keep up)",
            slipped as f64 / tick_hz * 1e3
        );
    }
    Ok(())
}
