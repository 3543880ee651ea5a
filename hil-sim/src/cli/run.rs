//! `hil-sim run`: a scene and a gait script, offline, as fast as it goes.
//!
//! The script goes through the same path as over a serial port: it is
//! uploaded to the firmware core frame by frame and run by it; only the
//! wall clock is missing.

use std::path::PathBuf;

use crate::output::OutDir;
use crate::sim::{Simulator, StartError};

/// Arguments of `hil-sim run`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene: a built-in name or a TOML file.
    #[arg(long)]
    pub scene: String,
    /// Gait script (TOML, see docs/gait-scripts.md).
    #[arg(long)]
    pub gait: PathBuf,
    /// Where to write coils.csv, trajectory.csv, switches.csv and the plots
    /// (default: out/run-SCENE, the scene's name with its control characters
    /// and path separators replaced by `_`). Those of an earlier run there
    /// that this one does not write are removed.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Simulated time after the program's end to keep running, s.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub settle_s: f64,
}

/// The longest program a simulated run takes (`hil-sim run`, and each
/// point of `hil-sim sweep`), s: an hour of simulated time. The device
/// takes programs far longer (a thousand segments of up to an hour), but a
/// run keeps every sample in memory until it writes them: an hour of a
/// robot scene is some hundreds of megabytes and a minute or more of work.
pub const MAX_PROGRAM_S: f64 = 3600.0;

/// Refuses a program longer than [`MAX_PROGRAM_S`], saying how long it is.
pub fn check_length(program: &helmsman_gait::Program) -> anyhow::Result<()> {
    let d = program.duration_s();
    if d > MAX_PROGRAM_S {
        anyhow::bail!(
            "the program lasts {} s, longer than the {MAX_PROGRAM_S} s a simulated run takes (its samples are kept in memory)",
            crate::sweep::format_value(d)
        );
    }
    Ok(())
}

/// Runs `hil-sim run`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = crate::scenes::load(&args.scene)?;
    let program = helmsman_gait::parse_file(&args.gait).map_err(|e| anyhow::anyhow!("{e}"))?;
    check_length(&program)
        .map_err(|e| anyhow::anyhow!("{}: {e}", super::shown(&args.gait.display().to_string())))?;
    if !(args.settle_s.is_finite() && (0.0..=3600.0).contains(&args.settle_s)) {
        anyhow::bail!(
            "--settle-s must be between 0 and 3600 s, got {}",
            args.settle_s
        );
    }
    let (out, named) = match args.out {
        Some(dir) => (dir, OutDir::Given),
        None => (
            PathBuf::from(format!("out/run-{}", super::path_part(&scene.name))),
            OutDir::Default,
        ),
    };
    crate::output::check_dir(&out, named)?;
    let mut sim = Simulator::new(&scene)?;
    sim.start_program(&program.segments).map_err(|e| {
        anyhow::anyhow!(
            "cannot start {}: {}",
            crate::cli::shown(&args.gait.display().to_string()),
            start_error(&e)
        )
    })?;
    let hz = f64::from(sim.tick_hz());
    // The program's own length, plus the ramp-down, plus a margin.
    let budget = ((program.duration_s() + 10.0) * hz) as u64;
    let settled = sim.run_until_idle(budget);
    if !settled {
        anyhow::bail!(
            "the program did not end within {:.1} s of simulated time",
            budget as f64 / hz
        );
    }
    sim.drive((args.settle_s * hz) as u64);
    let outputs = crate::output::write(&out, sim.records(), sim.tick_hz(), sim.world())?;
    for line in outputs.lines() {
        say!("{line}");
    }
    print_switches(&sim)?;
    if let Some(e) = sim.world_error() {
        anyhow::bail!("the robot model stopped: {e}");
    }
    // A fault ends the program early and the device stops driving: the run
    // did not do what its script says, and a script that runs it must see
    // that in the exit status. The outputs above hold what it did.
    if let Some(fault) = sim.device().fault() {
        anyhow::bail!(
            "device fault: {} at tick {} ({:.3} s); the program was cut short there",
            helmsman_gait::explain::fault(&fault.fault),
            fault.tick,
            fault.tick as f64 / f64::from(sim.tick_hz())
        );
    }
    Ok(())
}

/// Prints every switch of the run with the field that made it (the lines of
/// `switches.csv`, for a person).
pub fn print_switches(sim: &Simulator) -> anyhow::Result<()> {
    for line in switch_lines(sim) {
        say!("{line}");
    }
    Ok(())
}

/// The lines [`print_switches`] prints.
pub fn switch_lines(sim: &Simulator) -> Vec<String> {
    sim.world().map_or_else(Vec::new, |world| {
        let samples = crate::output::samples(sim.records());
        crate::output::describe_switches(&crate::output::scenery(world, &samples))
    })
}

/// Why a program could not be started, as a sentence: the device's refusal
/// in words (a `ProgramTooLarge` says how many segments the device stores).
pub fn start_error(e: &StartError) -> String {
    match e {
        StartError::Refused { request, reason } => format!(
            "the device refused {request}: {}",
            helmsman_gait::explain::nack(reason)
        ),
        other => other.to_string(),
    }
}
