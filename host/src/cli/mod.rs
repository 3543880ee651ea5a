//! Command-line parsing, dispatch, and the mapping of every failure to one
//! line of advice and a distinct exit code.

// Printing that cannot panic: `println!` panics when its stream is gone (a
// closed pipe, a terminal that hung up), and a command that still has to
// ramp the rig down must not die of a message it could not show.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
macro_rules! note {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

mod device;
mod exit;
mod monitor;
mod output;
mod script;
mod signals;
mod sim;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};
use helmsman_host::flags;

pub use exit::{Code, Failure};

/// Drives a 3-axis Helmholtz coil rig: gait scripts, a device over a serial
/// port, and demonstrations on a simulated rig.
///
/// Exit codes: 0 success; 1 bad usage or an invalid script; 2 the device (or
/// the host, with the device's limits) refused a request; 3 the link failed
/// (no such port, port busy, no reply, disconnected, device silent); 4 the
/// device speaks another protocol version; 5 a fault latched during a run;
/// 6 the simulator is missing or failed; 7 stopped from another terminal
/// (`helmsman stop`), fields ramped down; 129, 130, 143 stopped by SIGHUP,
/// SIGINT (Ctrl-C) or SIGTERM, fields ramped down.
#[derive(Debug, Parser)]
#[command(name = "helmsman", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where the device is and how patient to be with it, resolved.
#[derive(Debug, Clone)]
pub struct PortArgs {
    port: String,
    baud: u32,
    timeout_ms: u64,
}

/// Where the device is and how patient to be with it, as given.
#[derive(Debug, Clone, clap::Args)]
pub struct PortFlags {
    /// Serial port of the device (e.g. /dev/ttyACM0, or a pty like
    /// /dev/pts/3), or tcp://HOST:PORT (e.g. `hil-sim serve --tcp`). Default: $HELMSMAN_PORT, else `port = "..."` in
    /// $XDG_CONFIG_HOME/helmsman/config.toml (~/.config/helmsman/config.toml).
    #[arg(long, short, value_parser = flags::port)]
    port: Option<String>,
    #[command(flatten)]
    line: LineFlags,
}

/// The line's speed and the patience with replies, shared by every command
/// that talks to a device.
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct LineFlags {
    /// Baud rate (ignored by pseudo-terminals).
    #[arg(long, default_value_t = helmsman_host::serial::DEFAULT_BAUD, value_parser = flags::baud, allow_negative_numbers = true)]
    baud: u32,
    /// Reply timeout per attempt, in milliseconds (1 to 60000).
    #[arg(long, default_value_t = 300, value_parser = flags::timeout_ms, allow_negative_numbers = true)]
    timeout_ms: u64,
}

/// The device a script is checked against, if any.
#[derive(Debug, Clone, clap::Args)]
pub struct ProbeArgs {
    /// Check against the device on this port (a serial port or
    /// tcp://HOST:PORT; its limits, slew limits, tick
    /// and program capacity, from its `Info`) instead of the firmware's
    /// defaults. Only this flag connects: the default port is not used.
    #[arg(long, short, value_parser = flags::port)]
    port: Option<String>,
    #[command(flatten)]
    line: LineFlags,
    /// The telemetry rate a `run` would record at, Hz (1 to 1000): a waveform
    /// at half this frequency or more is reported as aliased.
    #[arg(long, default_value_t = 100, value_parser = flags::telemetry_hz, allow_negative_numbers = true)]
    telemetry_hz: u16,
    /// Report a waveform the slew limit reshapes, or a duration the tick
    /// rounds, by more than this percentage.
    #[arg(long, default_value = "10", value_parser = flags::tolerance, allow_negative_numbers = true)]
    tolerance: f64,
}

impl PortFlags {
    /// The port from the flag, the environment or the configuration file.
    fn resolve(self) -> Result<PortArgs, Failure> {
        let env = std::env::var(helmsman_host::settings::PORT_VAR).ok();
        let config = helmsman_host::settings::config_path();
        let (port, _) = helmsman_host::settings::port(self.port, env, config.as_deref())
            .map_err(|e| Failure::new(Code::Usage, e.to_string()))?;
        Ok(PortArgs {
            port,
            baud: self.line.baud,
            timeout_ms: self.line.timeout_ms,
        })
    }
}

impl ProbeArgs {
    /// The port arguments, when `--port` was given.
    fn port(&self) -> Option<PortArgs> {
        self.port.as_ref().map(|p| PortArgs {
            port: p.clone(),
            baud: self.line.baud,
            timeout_ms: self.line.timeout_ms,
        })
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List serial ports with what is known about them.
    Ports {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Show the device's description of itself (firmware, limits, rates).
    Info {
        #[command(flatten)]
        port: PortFlags,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Show what the device is doing (asked through the `run` or `set`
    /// holding the port, when one does).
    Status {
        #[command(flatten)]
        port: PortFlags,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Validate a gait script against a device (the firmware's defaults
    /// without --port); summarise its duration and peak field per axis, and
    /// warn of waveforms the slew limit reshapes or the telemetry aliases.
    Check {
        /// The gait script (TOML).
        script: PathBuf,
        #[command(flatten)]
        probe: ProbeArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print the exact per-tick setpoints of a script as the firmware computes
    /// them; the warnings of `check` go to standard error.
    Preview {
        /// The gait script (TOML).
        script: PathBuf,
        #[command(flatten)]
        probe: ProbeArgs,
        /// Print CSV `t_s,bx_mt,by_mt,bz_mt` (the only format).
        #[arg(long, required = true)]
        csv: bool,
        /// Down-sample to this rate in Hz (picks device ticks, never interpolates).
        #[arg(long, value_parser = flags::rate_hz, allow_negative_numbers = true)]
        rate: Option<f64>,
        /// Write to this file instead of standard output.
        #[arg(long, short)]
        output: Option<PathBuf>,
        /// Control tick rate of the device to preview, 1 to 1000000 Hz
        /// (default: the device's with --port, else the firmware's).
        #[arg(long, value_parser = flags::tick_hz, allow_negative_numbers = true)]
        tick_hz: Option<u32>,
    },
    /// Plot the three axes of a script over time (SVG or PNG by extension).
    Plot {
        /// The gait script (TOML).
        script: PathBuf,
        /// Output file, .svg or .png.
        #[arg(long, short)]
        output: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Upload and run a script, with progress; Ctrl-C, SIGTERM or SIGHUP stops with a
    /// controlled ramp-down, and the recording and plot keep what arrived.
    Run {
        /// The gait script (TOML).
        script: PathBuf,
        #[command(flatten)]
        port: PortFlags,
        /// Record the telemetry to this CSV file, written as it arrives
        /// (an existing file is kept unless --force).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Replace an existing --record file.
        #[arg(long)]
        force: bool,
        /// Plot the recorded fields to this file (.svg or .png).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Telemetry rate in Hz (1 to 1000).
        #[arg(long, default_value_t = 100, value_parser = flags::telemetry_hz, allow_negative_numbers = true)]
        telemetry_hz: u16,
        /// Print a JSON summary at the end.
        #[arg(long)]
        json: bool,
    },
    /// Hold constant fields (mT) until Ctrl-C or --for elapses, then ramp down.
    Set {
        #[command(flatten)]
        port: PortFlags,
        /// Field on x: mT as a number (10, -2.5) or with a unit ("10 mT").
        #[arg(long, allow_hyphen_values = true, value_parser = flags::field_mt)]
        x: Option<f32>,
        /// Field on y: mT as a number or with a unit.
        #[arg(long, allow_hyphen_values = true, value_parser = flags::field_mt)]
        y: Option<f32>,
        /// Field on z: mT as a number or with a unit.
        #[arg(long, allow_hyphen_values = true, value_parser = flags::field_mt)]
        z: Option<f32>,
        /// Hold for this long (e.g. "2 s", at most 24 h) instead of until Ctrl-C.
        #[arg(long = "for", allow_hyphen_values = true, value_parser = flags::hold)]
        hold: Option<Duration>,
        /// Print a JSON summary at the end.
        #[arg(long)]
        json: bool,
    },
    /// Watch the device live: setpoints, currents, state, segment and
    /// progress, faults. Beside a `run` or `set` that holds the port it
    /// shows what that command receives; on a free port it subscribes
    /// itself. One JSON line per sample with --json or when standard
    /// output is not a terminal; q or Ctrl-C quits.
    Monitor {
        #[command(flatten)]
        port: PortFlags,
        /// Telemetry rate asked of the device when this monitor opens the
        /// port itself, Hz (1 to 1000); beside a run, the run's rate.
        #[arg(long, default_value_t = 20, value_parser = flags::telemetry_hz, allow_negative_numbers = true)]
        telemetry_hz: u16,
        /// Watch for this long (e.g. "5 s", at most 24 h), then quit.
        #[arg(long = "for", allow_hyphen_values = true, value_parser = flags::watch_time)]
        watch: Option<Duration>,
        /// Quit after this many samples (1 to 1000000000).
        #[arg(long, value_parser = flags::sample_count, allow_negative_numbers = true)]
        samples: Option<u64>,
        /// Print one JSON line per sample instead of the live view.
        #[arg(long)]
        json: bool,
    },
    /// Controlled stop: ramp every axis to zero (through the `run` or
    /// `set` holding the port, when one does).
    Stop {
        #[command(flatten)]
        port: PortFlags,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Emergency stop: zero output now and latch a fault until `clear`
    /// (sent at once through the `run` or `set` holding the port, when one
    /// does; on the port itself, before any handshake, and taken by a device
    /// of any protocol version).
    Estop {
        #[command(flatten)]
        port: PortFlags,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Clear a latched fault.
    Clear {
        #[command(flatten)]
        port: PortFlags,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Print a shell completion script, e.g. `helmsman completions bash >
    /// ~/.local/share/bash-completion/completions/helmsman`.
    Completions {
        /// The shell: bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
    /// Run a demonstration of the study on a simulated rig and write its pictures.
    Demo {
        /// The demonstration (see --list).
        #[arg(required_unless_present = "list")]
        name: Option<String>,
        /// List the demonstrations.
        #[arg(long)]
        list: bool,
        /// Output directory (default out/demo-NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON (the list, or the files written and the run's summary).
        #[arg(long)]
        json: bool,
    },
}

/// Parses the arguments, runs the command, and reports a failure as one line.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            match e.kind() {
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                    let _ = e.print();
                }
                // A refusal quotes the value as typed: escape its control
                // characters (the help and version are this program's text).
                _ => note!(
                    "{}",
                    helmsman_host::text::printable_lines(e.render().to_string().trim_end())
                ),
            }
            return match e.kind() {
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                    ExitCode::SUCCESS
                }
                _ => Code::Usage.into(),
            };
        }
    };
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => {
            note!("error: cannot start the async runtime: {e}");
            return Code::Usage.into();
        }
    };
    match runtime.block_on(dispatch(cli.command)) {
        Ok(code) => code.into(),
        Err(f) => {
            note!("error: {}", f.message);
            f.code.into()
        }
    }
}

async fn dispatch(command: Command) -> Result<Code, Failure> {
    match command {
        Command::Ports { json } => device::ports(json),
        Command::Info { port, json } => device::info(&port.resolve()?, json).await,
        Command::Status { port, json } => device::status(&port.resolve()?, json).await,
        Command::Check {
            script,
            probe,
            json,
        } => script::check(&script, &probe, json).await,
        Command::Preview {
            script,
            probe,
            csv: _,
            rate,
            output,
            tick_hz,
        } => script::preview(&script, &probe, rate, output.as_deref(), tick_hz).await,
        Command::Plot {
            script,
            output,
            json,
        } => script::plot(&script, &output, None, json),
        Command::Run {
            script,
            port,
            record,
            force,
            plot,
            telemetry_hz,
            json,
        } => {
            let program = script::load(&script)?;
            device::run(
                &port.resolve()?,
                &program,
                device::RunOutputs {
                    script: &script.display().to_string(),
                    record: record.as_deref(),
                    force,
                    plot: plot.as_deref(),
                    telemetry_hz,
                    json,
                    summary: None,
                },
            )
            .await
        }
        Command::Set {
            port,
            x,
            y,
            z,
            hold,
            json,
        } => device::set(&port.resolve()?, [x, y, z], hold, json).await,
        Command::Monitor {
            port,
            telemetry_hz,
            watch,
            samples,
            json,
        } => {
            monitor::monitor(
                &port.resolve()?,
                telemetry_hz,
                monitor::Bounds {
                    duration: watch,
                    samples,
                },
                json,
            )
            .await
        }
        Command::Stop { port, json } => {
            device::simple(&port.resolve()?, device::Simple::Stop, json).await
        }
        Command::Estop { port, json } => {
            device::simple(&port.resolve()?, device::Simple::EmergencyStop, json).await
        }
        Command::Clear { port, json } => {
            device::simple(&port.resolve()?, device::Simple::ClearFault, json).await
        }
        Command::Completions { shell } => {
            use clap::CommandFactory as _;
            let mut out = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "helmsman", &mut out);
            use std::io::Write as _;
            // A closed pipe (`| head`) is not a failure.
            let _ = std::io::stdout().write_all(&out);
            Ok(Code::Ok)
        }
        Command::Demo {
            name,
            list,
            out,
            json,
        } => {
            if list {
                sim::list(json);
                Ok(Code::Ok)
            } else {
                sim::demo(name.as_deref().unwrap_or_default(), out, json).await
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Every command line with an arbitrary value for each flag that takes
    /// one.
    fn command_lines() -> impl Strategy<Value = Vec<String>> {
        let value = prop_oneof![
            any::<f64>().prop_map(|v| v.to_string()),
            any::<i64>().prop_map(|v| v.to_string()),
            any::<u64>().prop_map(|v| v.to_string()),
            "[-+0-9.eE]{0,12}( ?(s|ms|mT|T|Hz|min))?",
            "\\PC{0,16}",
        ];
        let before: [&[&str]; 8] = [
            &["set", "--port", "p", "--x"],
            &["set", "--port", "p", "--y"],
            &["set", "--port", "p", "--z", "1", "--for"],
            &["set", "--port", "p", "--x", "1", "--timeout-ms"],
            &["info", "--port", "p", "--baud"],
            &["preview", "s.toml", "--csv", "--tick-hz"],
            &["preview", "s.toml", "--csv", "--rate"],
            &["run", "s.toml", "--port", "p", "--telemetry-hz"],
        ];
        (0..before.len(), value).prop_map(move |(i, v)| {
            let mut line: Vec<String> = before[i].iter().map(|s| s.to_string()).collect();
            line.push(v);
            line
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        /// Parsing never panics, and a parsed command holds only values the
        /// commands can use as they are: nothing is converted after this.
        #[test]
        fn any_flag_value_parses_or_is_refused_without_a_panic(args in command_lines()) {
            let parsed = Cli::try_parse_from(std::iter::once("helmsman".to_owned()).chain(args));
            match parsed {
                Ok(Cli { command: Command::Set { x, y, z, hold, port, .. } }) => {
                    for v in [x, y, z].into_iter().flatten() {
                        prop_assert!(v.is_finite());
                    }
                    if let Some(h) = hold {
                        prop_assert!(h > Duration::ZERO && h <= flags::MAX_HOLD);
                    }
                    prop_assert!(port.line.timeout_ms >= 1 && port.line.timeout_ms <= flags::MAX_TIMEOUT_MS);
                }
                Ok(Cli { command: Command::Preview { tick_hz, rate, .. } }) => {
                    if let Some(t) = tick_hz {
                        prop_assert!((1..=flags::MAX_PREVIEW_TICK_HZ).contains(&t));
                    }
                    if let Some(r) = rate {
                        prop_assert!(r.is_finite() && r > 0.0);
                    }
                }
                Ok(Cli { command: Command::Run { telemetry_hz, .. } }) => {
                    prop_assert!((1..=helmsman_protocol::limits::MAX_TELEMETRY_HZ).contains(&telemetry_hz));
                }
                Ok(Cli { command: Command::Info { port, .. } }) => prop_assert!(port.line.baud >= 1),
                Ok(_) => {}
                Err(e) => {
                    // A usage error, rendered without a panic.
                    let _ = e.render().to_string();
                }
            }
        }
    }
}
