//! `hil-sim`: the simulated helmsman rig.

use clap::{Parser, Subcommand};
use helmsman_sim::cli;

/// A simulated 3-axis Helmholtz coil rig with the bistable kirigami robot.
#[derive(Parser)]
#[command(name = "hil-sim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the default coil rig.
    Coil(cli::coil::Args),
    /// Field of the rig at given points for given coil currents.
    Field(cli::field::Args),
    /// Elastic energy of one kirigami unit over the tilt angle.
    Energy(cli::energy::Args),
    /// The slit or hinge width where bistability appears or disappears.
    Critical(cli::critical::Args),
    /// Quasi-static switching fields of a YS unit.
    Threshold(cli::threshold::Args),
    /// Run a scene offline with a gait script.
    Run(cli::run::Args),
    /// Serve the simulated rig on a pseudo-terminal (or TCP) in real time.
    Serve(cli::serve::Args),
    /// List the built-in scenes.
    Scenes(cli::scenes::Args),
    /// Measure speed against accuracy of every scene at several fidelities.
    Bench(cli::bench::Args),
    /// Run a scene and gait at every point of a parameter grid, on every core.
    Sweep(cli::sweep::Args),
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().command {
        Command::Coil(a) => cli::coil::run(a),
        Command::Field(a) => cli::field::run(a),
        Command::Energy(a) => cli::energy::run(a),
        Command::Critical(a) => cli::critical::run(a),
        Command::Threshold(a) => cli::threshold::run(a),
        Command::Run(a) => cli::run::run(a),
        Command::Serve(a) => cli::serve::run(a),
        Command::Scenes(a) => cli::scenes::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // A reader that stopped early (`| head -1`) took what it wanted:
        // that is no failure, and there is no one to tell.
        Err(e) if cli::is_stdout_closed(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // Written without `eprintln!`, which panics when standard error
            // is a closed pipe too.
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "hil-sim: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
