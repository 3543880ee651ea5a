//! `hil-sim serve`: the simulated rig behind a pseudo-terminal (or TCP), in
//! real time.

use std::io::{BufRead as _, Write as _};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use helmsman_protocol::MAX_FRAME_LEN;

use crate::output::OutDir;
use crate::sim::{Keep, Simulator};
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
    /// exit: every 10 ms sample of a session up to about 1.5 h long; of a
    /// longer one every second sample, every fourth, and so on, so that the
    /// memory a session takes stays bounded. Those of an earlier run there
    /// that this one does not write are removed.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Stop after this many seconds of wall time.
    #[arg(long = "for", value_name = "SECONDS", value_parser = seconds, allow_hyphen_values = true)]
    pub for_s: Option<f64>,
    /// Also stop when standard input reaches its end: for a parent process
    /// that stops the rig by closing the pipe it holds.
    #[arg(long)]
    pub stdin_stop: bool,
}

/// The most 10 ms samples a served session keeps for `--out`: about 1.5 h
/// of them (some 100 to 300 MB with a robot), more than the longest
/// offline run.
pub const SESSION_SAMPLES: usize = 1 << 19;

/// Longest `--for`, s: a year.
const MAX_FOR_S: f64 = 3.2e7;

/// Parses `--for`: seconds, positive and finite.
fn seconds(text: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .trim_end_matches('s')
        .trim()
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    if v.is_finite() && v > 0.0 && v <= MAX_FOR_S {
        Ok(v)
    } else {
        Err(format!(
            "{text:?}: must be more than 0 and at most {MAX_FOR_S} s"
        ))
    }
}

/// Runs `hil-sim serve` until SIGINT or SIGTERM, the end of `--for`, or,
/// with `--stdin-stop`, the end of its standard input. Whatever its
/// standard input is (a terminal, /dev/null, a closed pipe), it serves on
/// without `--stdin-stop`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = crate::scenes::load(args.scene.as_deref().unwrap_or("coil-only"))?;
    // Checked before serving: a session's outputs are only written when it
    // ends, and a directory that cannot take them must not be found then.
    if let Some(dir) = &args.out {
        crate::output::check_dir(dir, OutDir::Given)?;
    }
    let mut sim = Simulator::new(&scene)?;
    // A session may last days: without --out nothing reads the samples,
    // and with it they are kept evenly thinned within a bound.
    sim.keep_records(match args.out {
        Some(_) => Keep::at_most(SESSION_SAMPLES),
        None => Keep::None,
    });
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
    if args.stdin_stop {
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
    show(format_args!("{what}: {}", link.address()));
    show(format_args!("scene: {}", super::shown(&scene.name)));
    let how = match (args.for_s, args.stdin_stop) {
        (Some(s), _) => format!(
            "after {} s, or on Ctrl-C / SIGTERM",
            crate::sweep::format_value(s)
        ),
        (None, true) => "on Ctrl-C / SIGTERM or at the end of standard input".into(),
        (None, false) => "on Ctrl-C / SIGTERM".into(),
    };
    show(format_args!("stops: {how}"));

    let until = args
        .for_s
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    serve(&mut sim, link.as_mut(), &stop, until)?;

    if let Some(dir) = &args.out {
        let outputs = crate::output::write(dir, sim.records(), sim.tick_hz(), sim.world())?;
        for line in outputs.lines() {
            show(format_args!("{line}"));
        }
        for line in super::run::switch_lines(&sim) {
            show(format_args!("{line}"));
        }
    }
    Ok(())
}

/// Prints a line to standard output and flushes it (a parent reads the
/// address as soon as it is printed), ignoring a closed stream: the rig
/// serves on, and writes its outputs, whether or not anyone reads what it
/// prints.
fn show(args: std::fmt::Arguments<'_>) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_fmt(args);
    let _ = out.write_all(b"\n");
    let _ = out.flush();
}

/// Most simulated time the loop runs behind the wall clock before it lets
/// the clock slip, s. Catching up a longer lag in a burst would let the
/// device see a silent link: its ticks would race past the host's
/// heartbeats, which arrive in wall time.
pub const MAX_LAG_S: f64 = 0.05;

/// How long the loop keeps polling without sleeping after bytes arrived.
/// A host in a conversation sends its next request within a round trip of
/// the last reply; polling through that window saves it the wake-up of a
/// sleeping process (tens of microseconds on a virtual machine, more on a
/// loaded one). Only received bytes open the window, so a silent host (or
/// one that only reads telemetry) costs nothing.
pub const POLL_AFTER_RX: Duration = Duration::from_micros(150);

/// The real-time loop: the rig's tick count follows the wall clock; bytes
/// are delivered at the tick they arrive and replies sent as they are made.
/// When the simulation cannot keep up (a robot model at a snap, a loaded
/// machine), simulated time slips behind the wall clock instead of racing
/// to catch up, and the total slip is reported at the end.
fn serve(
    sim: &mut Simulator,
    link: &mut dyn Link,
    stop: &AtomicBool,
    until: Option<Instant>,
) -> anyhow::Result<()> {
    let tick_hz = f64::from(sim.tick_hz());
    let max_lag = (MAX_LAG_S * tick_hz) as u64;
    let start = Instant::now();
    let mut slipped = 0u64;
    let mut rx = [0u8; 4096];
    let mut tx = [0u8; MAX_FRAME_LEN];
    let mut reported = false;
    let mut rx_at = start;
    while !stop.load(Ordering::SeqCst) && until.is_none_or(|u| Instant::now() < u) {
        let mut idle = true;
        // Drain what has arrived.
        while let Read::Data(n) = link.read(&mut rx)? {
            sim.receive(&rx[..n]);
            idle = false;
            rx_at = Instant::now();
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
            note!("hil-sim: the robot model stopped (the rig goes on without it): {e}");
            reported = true;
        }
        while let Some(n) = sim.pop_tx(&mut tx) {
            link.write(&tx[..n])?;
            idle = false;
        }
        if idle && target <= sim.tick() && rx_at.elapsed() < POLL_AFTER_RX {
            // Give the core away, but stay runnable.
            std::thread::yield_now();
        } else if idle && target <= sim.tick() {
            // Until the next tick is due, or a request arrives: a request
            // is then seen within the tick it arrives in.
            let next = (sim.tick() + slipped + 1) as f64 / tick_hz;
            let wait = (next - start.elapsed().as_secs_f64()).clamp(0.0, 1e-3);
            link.wait(Duration::from_secs_f64(wait))?;
        }
    }
    if slipped > 0 {
        note!(
            "hil-sim: simulated time slipped {:.0} ms behind the wall clock (the simulation could not keep up)",
            slipped as f64 / tick_hz * 1e3
        );
    }
    Ok(())
}
