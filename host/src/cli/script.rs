//! Commands on a script alone: `check`, `preview`, `plot`.

use std::io::Write;
use std::path::Path;

use helmsman_firmware::Config;
use helmsman_host::fidelity::{self, Refusal, Report};
use helmsman_host::gait::{self, Program};
use helmsman_host::{plot, preview};
use helmsman_protocol::limits::FIELD_LIMIT_MT;

use super::{Code, Failure, ProbeArgs};

/// The device a script is judged against: the one on `--port`, or the
/// firmware's defaults.
struct Target {
    config: Config,
    /// The device's program capacity (unknown without a device: boards
    /// differ).
    capacity: Option<u16>,
    /// What the configuration is, for the summary.
    source: String,
}

async fn target(probe: &ProbeArgs, tick_hz: Option<u32>) -> Result<Target, Failure> {
    let mut t = match probe.port() {
        Some(args) => {
            let client = super::device::connect_watching(&args).await?;
            let info = client.info().clone();
            Target {
                config: preview::config(Some(&info)),
                capacity: Some(info.program_capacity),
                source: format!("the device on {}", shown(Path::new(&args.port))),
            }
        }
        None => Target {
            config: preview::config(None),
            capacity: None,
            source: "the firmware's defaults".to_owned(),
        },
    };
    if let Some(tick) = tick_hz {
        t.config.tick_hz = tick;
        t.config = t.config.sanitized();
    }
    Ok(t)
}

/// The program checked against `target`; a refusal names the segment.
fn judge(
    path: &Path,
    program: &Program,
    target: &Target,
    probe: &ProbeArgs,
) -> Result<Report, Failure> {
    fidelity::check(
        program,
        &target.config,
        target.capacity,
        Some(probe.telemetry_hz),
        probe.tolerance,
    )
    .map_err(|e| refusal(path, target, e))
}

fn refusal(path: &Path, target: &Target, e: Refusal) -> Failure {
    Failure::new(
        Code::Refused,
        format!("{}: refused by {}: {e}", shown(path), target.source),
    )
}

/// Parses and checks a script; a failure lists every problem.
pub fn load(path: &Path) -> Result<Program, Failure> {
    gait::parse_file(path).map_err(|e| Failure::new(Code::Usage, e.to_string()))
}

/// A file name made safe to print.
fn shown(path: &Path) -> String {
    helmsman_host::text::printable(&path.display().to_string()).into_owned()
}

/// The warnings as JSON: each with its `message` line and `repeats`.
fn warnings_json(report: &Report, origin: &str) -> serde_json::Value {
    let lines = fidelity::render(report, origin);
    report
        .warnings
        .iter()
        .zip(&report.repeats)
        .zip(lines)
        .map(|((w, &n), line)| {
            let mut v = serde_json::to_value(w).unwrap_or_default();
            if let Some(o) = v.as_object_mut() {
                o.insert("repeats".into(), n.into());
                o.insert("message".into(), line.into());
            }
            v
        })
        .collect()
}

/// Characters of a script's name that `check` prints on a terminal.
const SHOWN_NAME_CHARS: usize = 200;

/// `name` as `check` prints it: whole up to [`SHOWN_NAME_CHARS`], else its
/// start and how long it is (the JSON summary has it whole).
fn clipped(name: &str) -> std::borrow::Cow<'_, str> {
    match name.char_indices().nth(SHOWN_NAME_CHARS) {
        None => name.into(),
        Some((end, _)) => format!(
            "{}… ({} characters; `check --json` has the whole name)",
            &name[..end],
            name.chars().count()
        )
        .into(),
    }
}

/// `check`: a summary of a valid script and its warnings, or every problem
/// in it.
pub async fn check(path: &Path, probe: &ProbeArgs, json: bool) -> Result<Code, Failure> {
    match gait::parse_file(path) {
        Ok(p) => {
            let target = target(probe, None).await?;
            let report = judge(path, &p, &target, probe)?;
            let peak = p.peak_mt();
            let limit = target.config.limits_mt;
            let origin = shown(path);
            if json {
                let c = &target.config;
                let v = serde_json::json!({
                    "valid": true,
                    "name": p.name,
                    "description": p.description,
                    "segments": p.segments.len(),
                    "checksum": format!("0x{:08x}", p.checksum()),
                    "duration_s": p.duration_s(),
                    "peak_mt": { "x": peak[0], "y": peak[1], "z": peak[2] },
                    "limit_mt": { "x": limit[0], "y": limit[1], "z": limit[2] },
                    "device": {
                        "source": target.source,
                        "tick_hz": c.tick_hz,
                        "slew_mt_per_s": { "x": c.slew_mt_per_s[0], "y": c.slew_mt_per_s[1], "z": c.slew_mt_per_s[2] },
                        "program_capacity": target.capacity,
                    },
                    "telemetry_hz": probe.telemetry_hz,
                    "tolerance": probe.tolerance,
                    "warnings": warnings_json(&report, &origin),
                });
                say!("{v:#}");
            } else {
                for line in fidelity::render(&report, &origin) {
                    note!("{line}");
                }
                say!("{origin}: valid for {}", target.source);
                say!("  name      {}", clipped(&p.name));
                match target.capacity {
                    Some(c) => say!("  segments  {} (the device stores {c})", p.segments.len()),
                    None => say!("  segments  {}", p.segments.len()),
                }
                say!("  duration  {:.3} s", p.duration_s());
                say!("  checksum  0x{:08x}", p.checksum());
                for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                    say!("  peak {axis}    {:.3} mT (limit {} mT)", peak[i], limit[i]);
                }
                say!("  warnings  {}", report.warnings.len());
            }
            Ok(Code::Ok)
        }
        Err(e) => {
            if json {
                let v = serde_json::json!({ "valid": false, "errors": e.diagnostics });
                say!("{v:#}");
                Err(Failure::new(
                    Code::Usage,
                    format!("{}: {} error(s)", shown(path), e.diagnostics.len()),
                ))
            } else {
                Err(Failure::new(Code::Usage, e.to_string()))
            }
        }
    }
}

/// The device configuration previewed: the firmware's, at `tick_hz`.
fn config(tick_hz: Option<u32>) -> helmsman_firmware::Config {
    let mut config = preview::config(None);
    if let Some(t) = tick_hz {
        config.tick_hz = t;
    }
    config.sanitized()
}

fn refused(e: preview::PreviewError) -> Failure {
    Failure::new(Code::Refused, e.to_string())
}

/// `preview`: the per-tick setpoints as CSV, to a file or standard output;
/// the warnings of `check` to standard error.
pub async fn preview(
    path: &Path,
    probe: &ProbeArgs,
    rate: Option<f64>,
    output: Option<&Path>,
    tick_hz: Option<u32>,
) -> Result<Code, Failure> {
    if let Some(o) = output {
        super::output::check_writable(o, "--output", super::output::Existing::Replace)?;
        super::output::check_not_input(o, "--output", &[path])?;
    }
    let program = load(path)?;
    let target = target(probe, tick_hz).await?;
    // Known only now (the device's, with --port): a preview has a row per
    // tick at most, and a faster rate would be one replaced in silence.
    if let Some(r) = rate {
        let tick = target.config.tick_hz;
        if r > f64::from(tick) {
            return Err(Failure::new(
                Code::Usage,
                format!(
                    "--rate {r} Hz is above the tick rate previewed, {tick} Hz ({}): a preview has \
                     at most one row per tick; give --rate at most {tick} Hz, or leave it out for \
                     every tick",
                    if tick_hz.is_some() {
                        "--tick-hz".to_owned()
                    } else {
                        target.source.clone()
                    }
                ),
            ));
        }
    }
    let mut judge = fidelity::Judge::new(
        &program,
        &target.config,
        target.capacity,
        Some(probe.telemetry_hz),
        probe.tolerance,
    )
    .map_err(|e| refusal(path, &target, e))?;
    // Judged from the same pass that writes the rows: the warnings follow
    // the CSV, on standard error, once every tick has been seen.
    // Written as computed: constant memory, and `| head` ends it early.
    let rows = preview::rows_with(&program, target.config, rate, |s| judge.observe_sample(s))
        .map_err(refused)?;
    let to = match output {
        Some(file) => format!(" to {}", shown(file)),
        None => " to standard output".to_owned(),
    };
    let io =
        |e: std::io::Error| Failure::new(Code::Usage, format!("cannot write the preview{to}: {e}"));
    let complete = match output {
        Some(file) => {
            // A regular file is written beside itself and renamed over it
            // once complete: a preview stopped on the way leaves no file cut
            // mid-row, and an earlier one stays whole until then. A device,
            // a pipe (`/dev/stdout`) or a symbolic link is written as it is.
            let special = std::fs::symlink_metadata(file).is_ok_and(|m| !m.is_file());
            let mut partial = file.as_os_str().to_owned();
            partial.push(".partial");
            let partial = std::path::PathBuf::from(partial);
            let target = if special { file } else { partial.as_path() };
            let done = std::fs::File::create(target).and_then(|f| {
                let mut f = std::io::BufWriter::new(f);
                preview::write_csv_rows(&mut f, rows)?;
                f.flush()?;
                if special {
                    Ok(())
                } else {
                    std::fs::rename(&partial, file)
                }
            });
            if done.is_err() && !special {
                // What was written of it is no preview: nothing is left.
                let _ = std::fs::remove_file(&partial);
            }
            done.map_err(io)?;
            true
        }
        None => {
            let stdout = std::io::stdout();
            let mut lock = std::io::BufWriter::new(stdout.lock());
            match preview::write_csv_rows(&mut lock, rows).and_then(|()| lock.flush()) {
                Ok(()) => true,
                // A reader that stops early (`| head`) is not a failure;
                // what it did not take is not judged.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => false,
                Err(e) => return Err(io(e)),
            }
        }
    };
    if complete {
        for line in fidelity::render(&judge.finish(), &shown(path)) {
            note!("{line}");
        }
    }
    Ok(Code::Ok)
}

/// The most ticks `plot` steps through.
const MAX_PLOT_TICKS: f64 = 1e9;

/// `plot`: the setpoints drawn to an SVG or PNG file.
pub fn plot(path: &Path, output: &Path, tick_hz: Option<u32>, json: bool) -> Result<Code, Failure> {
    super::output::check_plot(output, "--output")?;
    super::output::check_not_input(output, "--output", &[path])?;
    let program = load(path)?;
    let config = config(tick_hz);
    // A plot steps the device's limiter through every tick; past this many
    // it would run for minutes to hours with nothing to show (a day of
    // holds is 8.6e8 ticks at 10 kHz, some twenty seconds).
    let ticks = program.duration_s() * f64::from(config.tick_hz);
    if ticks > MAX_PLOT_TICKS {
        return Err(Failure::new(
            Code::Usage,
            format!(
                "{}: the program lasts {:.1} h, {ticks:.2e} ticks at {} Hz; a plot steps through \
                 every tick and takes at most {MAX_PLOT_TICKS:.0e} of them: plot a shorter part \
                 of it, or `helmsman check` it, which skips the holds",
                shown(path),
                program.duration_s() / 3600.0,
                config.tick_hz
            ),
        ));
    }
    // Reduced as computed: a long program's plot takes bounded memory.
    let points: plot::Envelope = preview::rows(&program, config, None)
        .map_err(refused)?
        .map(|r| (r.t_s, r.setpoint_mt))
        .collect();
    let marks = plot::boundaries(&program);
    plot::fields_with(
        output,
        &format!("{}: field setpoints", program.name),
        &points,
        FIELD_LIMIT_MT,
        &plot::Extras {
            boundaries: &marks,
            ..plot::Extras::default()
        },
    )
    .map_err(|e| {
        Failure::new(
            Code::Usage,
            helmsman_host::text::printable(&e.to_string()).into_owned(),
        )
    })?;
    let shown_output = helmsman_host::text::printable(&output.display().to_string()).into_owned();
    if json {
        let v = serde_json::json!({
            "script": shown(path),
            "output": shown_output,
            "duration_s": program.duration_s(),
        });
        say!("{v:#}");
    } else {
        say!("{shown_output}");
    }
    Ok(Code::Ok)
}
