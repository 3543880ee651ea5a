//! Commands on a script alone: `check`, `preview`, `plot`.

use std::io::Write;
use std::path::Path;

use helmsman_host::gait::{self, Program};
use helmsman_host::{plot, preview};
use helmsman_protocol::limits::FIELD_LIMIT_MT;

use super::{Code, Failure};

/// Parses and checks a script; a failure lists every problem.
pub fn load(path: &Path) -> Result<Program, Failure> {
    gait::parse_file(path).map_err(|e| Failure::new(Code::Usage, e.to_string()))
}

/// A file name made safe to print.
fn shown(path: &Path) -> String {
    helmsman_host::text::printable(&path.display().to_string()).into_owned()
}

/// `check`: a summary of a valid script, or every problem in it.
pub fn check(path: &Path, json: bool) -> Result<Code, Failure> {
    match gait::parse_file(path) {
        Ok(p) => {
            let peak = p.peak_mt();
            if json {
                let v = serde_json::json!({
                    "valid": true,
                    "name": p.name,
                    "description": p.description,
                    "segments": p.segments.len(),
                    "duration_s": p.duration_s(),
                    "peak_mt": { "x": peak[0], "y": peak[1], "z": peak[2] },
                    "limit_mt": { "x": FIELD_LIMIT_MT[0], "y": FIELD_LIMIT_MT[1], "z": FIELD_LIMIT_MT[2] },
                });
                say!("{v:#}");
            } else {
                say!("{}: valid", shown(path));
                say!("  name      {}", p.name);
                say!("  segments  {}", p.segments.len());
                say!("  duration  {:.3} s", p.duration_s());
                for (i, axis) in ["x", "y", "z"].iter().enumerate() {
                    say!(
                        "  peak {axis}    {:.3} mT (limit {} mT)",
                        peak[i],
                        FIELD_LIMIT_MT[i]
                    );
                }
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

/// `preview`: the per-tick setpoints as CSV, to a file or standard output.
pub fn preview(
    path: &Path,
    rate: Option<f64>,
    output: Option<&Path>,
    tick_hz: Option<u32>,
) -> Result<Code, Failure> {
    if let Some(o) = output {
        super::output::check_writable(o, "--output", super::output::Existing::Replace)?;
    }
    let program = load(path)?;
    // Written as computed: constant memory, and `| head` ends it early.
    let rows = preview::rows(&program, config(tick_hz), rate).map_err(refused)?;
    let io =
        |e: std::io::Error| Failure::new(Code::Usage, format!("cannot write the preview: {e}"));
    let quiet_pipe = |r: std::io::Result<()>| match r {
        // A reader that stops early (`| head`) is not a failure.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other,
    };
    match output {
        Some(file) => {
            let mut f = std::io::BufWriter::new(std::fs::File::create(file).map_err(io)?);
            preview::write_csv_rows(&mut f, rows).map_err(io)?;
        }
        None => {
            let stdout = std::io::stdout();
            let mut lock = std::io::BufWriter::new(stdout.lock());
            quiet_pipe(preview::write_csv_rows(&mut lock, rows).and_then(|()| lock.flush()))
                .map_err(io)?;
        }
    }
    Ok(Code::Ok)
}

/// `plot`: the setpoints drawn to an SVG or PNG file.
pub fn plot(path: &Path, output: &Path, tick_hz: Option<u32>) -> Result<Code, Failure> {
    super::output::check_plot(output, "--output")?;
    let program = load(path)?;
    // Reduced as computed: a long program's plot takes bounded memory.
    let points: plot::Envelope = preview::rows(&program, config(tick_hz), None)
        .map_err(refused)?
        .map(|r| (r.t_s, r.setpoint_mt))
        .collect();
    plot::fields_of(
        output,
        &format!("{}: field setpoints", program.name),
        &points,
        FIELD_LIMIT_MT,
    )
    .map_err(|e| {
        Failure::new(
            Code::Usage,
            helmsman_host::text::printable(&e.to_string()).into_owned(),
        )
    })?;
    say!(
        "{}",
        helmsman_host::text::printable(&output.display().to_string())
    );
    Ok(Code::Ok)
}
