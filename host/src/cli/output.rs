//! Output files: checked before anything runs, and the telemetry recording
//! written as it arrives so that whatever ends a run keeps what came.

use std::fs::File;
use std::io::{BufWriter, ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use helmsman_host::run::{self, Sample};
use helmsman_host::{plot, text};
use tokio::sync::Notify;

use super::{Code, Failure};

/// Whether an existing regular file may be replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Existing {
    /// Refuse, naming the flag that allows it.
    Keep,
    /// Replace it.
    Replace,
}

/// The directory a file named `path` goes into.
fn directory_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks that `path` (given to `flag`) can be written, before anything is
/// opened or sent: the directory exists and is writable, the name is not a
/// directory, and an existing regular file is only replaced when allowed.
/// Devices and pipes (`/dev/null`, `/dev/stdout`) are written, never
/// "replaced". Nothing is created.
pub fn check_writable(path: &Path, flag: &str, existing: Existing) -> Result<(), Failure> {
    let shown = text::printable(&path.display().to_string()).into_owned();
    let refuse = |why: String| Failure::new(Code::Usage, format!("{flag} {shown}: {why}"));
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return Err(refuse("is a directory; give a file name".into())),
        Ok(m) if m.is_file() && existing == Existing::Keep => {
            return Err(refuse(
                "already exists; pass --force to replace it, or choose another name".into(),
            ))
        }
        Ok(_) => {
            return nix::unistd::access(path, nix::unistd::AccessFlags::W_OK)
                .map_err(|e| refuse(format!("cannot be written ({})", e.desc())))
        }
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        Err(e) => return Err(refuse(format!("cannot be examined ({e})"))),
    }
    let dir = directory_of(path);
    let dir_shown = text::printable(&dir.display().to_string()).into_owned();
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(refuse(format!("{dir_shown} is not a directory"))),
        Err(e) if e.kind() == ErrorKind::NotFound => {
            return Err(refuse(format!(
                "the directory {dir_shown} does not exist; create it first"
            )))
        }
        Err(e) => return Err(refuse(format!("cannot examine {dir_shown} ({e})"))),
    }
    use nix::unistd::AccessFlags;
    nix::unistd::access(&dir, AccessFlags::W_OK | AccessFlags::X_OK).map_err(|e| {
        refuse(format!(
            "cannot create a file in {dir_shown} ({})",
            e.desc()
        ))
    })
}

/// Refuses an output `path` (given to `flag`) that names one of the files
/// the command reads, `inputs` (under any name: a link, `./`, another
/// path): writing it would destroy the input. Names that do not exist yet
/// cannot be an input; nothing is created.
pub fn check_not_input(path: &Path, flag: &str, inputs: &[&Path]) -> Result<(), Failure> {
    use std::os::unix::fs::MetadataExt;
    let Ok(out) = std::fs::metadata(path) else {
        return Ok(());
    };
    for input in inputs {
        let Ok(m) = std::fs::metadata(input) else {
            continue;
        };
        if m.dev() == out.dev() && m.ino() == out.ino() {
            return Err(Failure::new(
                Code::Usage,
                format!(
                    "{flag} {} is {}, which this command reads; writing it would destroy it: \
                     choose another name",
                    text::printable(&path.display().to_string()),
                    text::printable(&input.display().to_string()),
                ),
            ));
        }
    }
    Ok(())
}

/// Checks a plot's file name: its format by extension, then the file.
/// Plots are derived data, so an existing one is replaced.
pub fn check_plot(path: &Path, flag: &str) -> Result<(), Failure> {
    plot::format_of(path).map_err(|e| {
        Failure::new(
            Code::Usage,
            format!("{flag}: {}", text::printable(&e.to_string())),
        )
    })?;
    check_writable(path, flag, Existing::Replace)
}

/// Advice for an error writing a file, by kind.
pub fn advice(e: &std::io::Error) -> &'static str {
    match e.kind() {
        ErrorKind::StorageFull => "free space",
        ErrorKind::PermissionDenied => "fix the file's permissions",
        ErrorKind::NotFound => "check that its directory still exists",
        _ => "check the disk",
    }
}

/// The telemetry recording of one run, written row by row as samples
/// arrive (buffered), and drawn as it arrives into the bounded envelopes
/// the plot takes (a run of hours at 1 kHz keeps no more than one of
/// seconds), with the count of samples for the summary.
///
/// The file is created at the first sample, so a run refused before it
/// starts leaves nothing behind. A write error stops writing, is kept to be
/// reported, and wakes [`Recorder::failed`] so that the run can be stopped.
pub struct Recorder {
    path: Option<PathBuf>,
    /// What the recording is of, written above its CSV header.
    header: Option<run::RecordingHeader>,
    file: Option<BufWriter<File>>,
    error: Option<std::io::Error>,
    failed: Arc<Notify>,
    /// The device's field per current (mT/A), for the field of the
    /// currents, where it measures them.
    mt_per_a: Option<[f32; 3]>,
    /// Samples received.
    pub count: usize,
    /// The field setpoints, the currents and the field of the currents
    /// over time, as the plot draws them.
    pub setpoints: plot::Envelope,
    /// See `setpoints`.
    pub currents: plot::Envelope,
    /// See `setpoints`; only where the currents are measured (from the
    /// setpoint's currents it would be the setpoint again).
    pub field_of_currents: Option<plot::Envelope>,
}

impl Recorder {
    /// A recorder writing to `path`, or only counting and drawing the
    /// samples; `mt_per_a` is the device's field per current when it
    /// measures its currents, `None` when it does not.
    pub fn new(
        path: Option<&Path>,
        header: Option<run::RecordingHeader>,
        mt_per_a: Option<[f32; 3]>,
    ) -> Recorder {
        Recorder {
            path: path.map(Path::to_path_buf),
            header,
            file: None,
            error: None,
            failed: Arc::new(Notify::new()),
            mt_per_a,
            count: 0,
            setpoints: plot::Envelope::new(),
            currents: plot::Envelope::new(),
            field_of_currents: mt_per_a.map(|_| plot::Envelope::new()),
        }
    }

    /// Woken once when writing the recording fails.
    pub fn failed(&self) -> Arc<Notify> {
        self.failed.clone()
    }

    /// Counts `sample`, draws it and writes it.
    pub fn push(&mut self, sample: &Sample) {
        let (t, telemetry) = (sample.t_s, &sample.telemetry);
        self.count += 1;
        self.setpoints.push((t, telemetry.setpoint_mt));
        self.currents.push((t, telemetry.current_a));
        if let (Some(e), Some(k)) = (&mut self.field_of_currents, self.mt_per_a) {
            e.push((t, plot::field_of_currents(telemetry.current_a, k)));
        }
        if self.error.is_some() {
            return;
        }
        let Some(path) = &self.path else { return };
        let written = (|| {
            if self.file.is_none() {
                let mut f = BufWriter::new(File::create(path)?);
                match &mut self.header {
                    Some(h) => {
                        // The recording starts with its first sample.
                        h.started_utc = run::utc(std::time::SystemTime::now());
                        h.write(&mut f)?;
                    }
                    None => writeln!(f, "{}", run::TELEMETRY_CSV_HEADER)?,
                }
                self.file = Some(f);
            }
            let f = self.file.as_mut().expect("opened above");
            run::write_telemetry_row(f, sample)
        })();
        if let Err(e) = written {
            self.error = Some(e);
            self.file = None;
            // `notify_one` keeps the wake-up for a waiter that comes later.
            self.failed.notify_one();
        }
    }

    /// Flushes the file. `Ok(false)`: no recording was asked for, or no
    /// sample arrived (nothing was created); `Ok(true)`: written.
    pub fn finish(&mut self) -> Result<bool, std::io::Error> {
        if let Some(mut f) = self.file.take() {
            if let Err(e) = f.flush() {
                self.error = Some(e);
            }
        }
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(self.path.is_some() && self.count > 0),
        }
    }

    /// The file the recording goes to, when one was asked for.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::{State, Telemetry};

    /// Without a file the recorder keeps only a count and the plot's
    /// envelopes, and says that nothing was recorded; the field of the
    /// currents is drawn only where they are measured.
    #[test]
    fn a_recorder_counts_and_draws_what_comes_without_a_file() {
        let mut r = Recorder::new(None, None, Some([2.0; 3]));
        assert!(r.setpoints.is_empty());
        for i in 0..50_000u64 {
            let x = (i % 100) as f32 / 10.0;
            r.push(&Sample {
                t_s: i as f64 * 1e-3,
                telemetry: Telemetry {
                    tick: i,
                    state: State::Running,
                    segment: Some(0),
                    setpoint_mt: [x, 0.0, -x],
                    current_a: [x / 2.0, 0.0, 0.0],
                },
            });
        }
        assert_eq!(r.count, 50_000);
        assert!(!r.setpoints.is_empty());
        assert!(r.field_of_currents.as_ref().is_some_and(|e| !e.is_empty()));
        assert!(matches!(r.finish(), Ok(false)));
        assert!(Recorder::new(None, None, None).field_of_currents.is_none());
    }
}
