//! Running a program on a device: upload, subscribe, start, follow the
//! telemetry to the end, and stop in a controlled way when asked.
//!
//! `helmsman run` and `helmsman demo` both go through [`run_program`], so the
//! demonstration exercises exactly the path a lab uses.

use std::future::Future;
use std::io::Write;
use std::path::Path;
use std::time::Duration;

use helmsman_protocol::{FaultRecord, Info, Start, State, Telemetry};
use tokio::sync::broadcast::error::RecvError;

use crate::client::{Client, Error, Event, LinkError};
use crate::gait::Program;

/// How to run a program.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The program id used for the upload.
    pub program_id: u32,
    /// Telemetry rate asked for, in Hz (capped by the protocol's maximum).
    pub telemetry_hz: u16,
    /// Delay between the start command and the program's first tick, when
    /// the device can start at a given tick (gives every sample a known
    /// time origin).
    pub start_delay: Duration,
    /// Longest wait for the ramp-down after a stop.
    pub ramp_down_timeout: Duration,
    /// Whether [`Report::samples`] keeps every sample (the default). A
    /// caller that takes them as they come through [`Progress::sample`]
    /// (and a run of hours at a high telemetry rate, which would keep
    /// hundreds of megabytes) turns it off.
    pub keep_samples: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            program_id: 1,
            telemetry_hz: 100,
            start_delay: Duration::from_millis(100),
            ramp_down_timeout: Duration::from_secs(5),
            keep_samples: true,
        }
    }
}

/// One telemetry sample with its time from the program's start.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Seconds from the program's first tick (negative while armed).
    pub t_s: f64,
    /// The device's sample.
    pub telemetry: Telemetry,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The program played to its end and the device returned to idle.
    Completed,
    /// Stopped on request; the device ramped down to idle.
    Stopped,
    /// A fault latched during the run (output is zero).
    Faulted(FaultRecord),
}

/// The record of one run.
#[derive(Debug, Clone)]
pub struct Report {
    /// How it ended.
    pub outcome: Outcome,
    /// Every sample received, in order (none when
    /// [`RunOptions::keep_samples`] is off).
    pub samples: Vec<Sample>,
    /// The device tick of the program's first tick (when known exactly) or
    /// of the start command's acknowledgement.
    pub start_tick: u64,
    /// Telemetry samples lost on the way (gaps in the event counter).
    pub lost_samples: u64,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A request failed: the link, or a refusal.
    #[error(transparent)]
    Client(#[from] Error),
    /// The device did not come back to idle after a stop within the timeout.
    #[error("the device did not finish ramping down within {0:?}; check the rig")]
    RampDownTimeout(Duration),
}

/// What the caller sees while the program runs.
pub trait Progress {
    /// A new sample; `fraction` is the share of the program played, 0..=1.
    fn sample(&mut self, sample: &Sample, fraction: f64);
    /// A stop was requested and sent; waiting for the ramp-down.
    fn stopping(&mut self) {}
}

impl Progress for () {
    fn sample(&mut self, _: &Sample, _: f64) {}
}

/// Uploads `program`, runs it, and follows it to the end. When `stop`
/// resolves, sends a controlled stop and waits for the ramp-down.
///
/// Whatever happens after the start (except a lost link), the function
/// returns only once the device reports idle or a latched fault, so the
/// coils are ramped down.
pub async fn run_program(
    client: &Client,
    program: &Program,
    options: &RunOptions,
    progress: &mut dyn Progress,
    stop: impl Future<Output = ()>,
) -> Result<Report, RunError> {
    let info = client.info().clone();
    let tick_hz = info.tick_hz.max(1) as f64;
    // A device left holding a field from `set` refuses uploads as busy:
    // only uploads while idle are defined.
    let status = client.status().await?;
    if status.state == State::Faulted {
        if let Some(f) = status.fault {
            return Err(
                Error::Refused(helmsman_protocol::NackReason::Faulted { fault: f.fault }).into(),
            );
        }
    }
    client.upload(options.program_id, &program.segments).await?;
    let mut events = client.events();
    let rate = options
        .telemetry_hz
        .clamp(1, helmsman_protocol::limits::MAX_TELEMETRY_HZ);
    if info.capabilities & Info::CAP_TELEMETRY != 0 {
        client.subscribe(rate).await?;
    }
    let (start, mut start_tick) = if info.capabilities & Info::CAP_START_AT_TICK != 0 {
        let now = client.status().await?.tick;
        let at = now + (options.start_delay.as_secs_f64() * tick_hz).ceil() as u64;
        (Start::AtTick(at), at)
    } else {
        (Start::Now, 0)
    };
    // A stop asked for during the upload: the program is not started at
    // all rather than started and stopped at once.
    tokio::pin!(stop);
    let stopped_early = tokio::select! {
        biased;
        () = &mut stop => true,
        () = std::future::ready(()) => false,
    };
    if stopped_early {
        if info.capabilities & Info::CAP_TELEMETRY != 0 {
            let _ = client.subscribe(0).await;
        }
        return Ok(Report {
            outcome: Outcome::Stopped,
            samples: Vec::new(),
            start_tick,
            lost_samples: 0,
        });
    }
    client.run(options.program_id, start).await?;
    if start == Start::Now {
        start_tick = client.status().await?.tick;
    }

    let total_s = program.duration_s();
    let mut report = Report {
        outcome: Outcome::Completed,
        samples: Vec::new(),
        start_tick,
        lost_samples: 0,
    };
    // Counts lost samples, and recognises repeated and late ones, which a
    // plain "counter minus last" would take for a jump of 65535.
    let mut gaps = crate::fault::Gaps::new();
    let mut lagged = 0u64;
    let mut seen_active = false;
    let mut stopping = false;
    let mut stop_deadline: Option<tokio::time::Instant> = None;
    // A fault event comes before the sample that shows its zeroed output:
    // the run waits a few telemetry periods for that sample, so that a
    // recording ends on what the fault left.
    let mut fault: Option<(FaultRecord, tokio::time::Instant)> = None;
    let fault_grace = Duration::from_secs_f64((3.0 / f64::from(rate)).clamp(0.1, 1.0));
    let mut stop_armed = true;
    let end_tick = start_tick + (total_s * tick_hz).round() as u64;
    loop {
        let deadline = stop_deadline;
        let fault_at = fault.map(|(_, at)| at);
        tokio::select! {
            () = &mut stop, if stop_armed => {
                stop_armed = false;
                stopping = true;
                client.stop().await?;
                progress.stopping();
                stop_deadline = Some(tokio::time::Instant::now() + options.ramp_down_timeout);
            }
            () = async { tokio::time::sleep_until(deadline.expect("deadline")).await }, if deadline.is_some() => {
                return Err(RunError::RampDownTimeout(options.ramp_down_timeout));
            }
            () = async { tokio::time::sleep_until(fault_at.expect("fault")).await }, if fault_at.is_some() => {
                if let Some((record, _)) = fault {
                    report.outcome = Outcome::Faulted(record);
                }
                return Ok(report);
            }
            ev = events.recv() => match ev {
                Ok(Event::Telemetry { counter, sample }) => {
                    if gaps.seen(counter) {
                        continue;
                    }
                    gaps.push(counter);
                    report.lost_samples = gaps.lost() + lagged;
                    let state = sample.state;
                    let tick = sample.tick;
                    let s = Sample {
                        t_s: (tick as f64 - start_tick as f64) / tick_hz,
                        telemetry: sample,
                    };
                    let fraction = if total_s > 0.0 { (s.t_s / total_s).clamp(0.0, 1.0) } else { 1.0 };
                    progress.sample(&s, fraction);
                    if options.keep_samples {
                        report.samples.push(s);
                    }
                    if matches!(state, State::Running | State::RampingDown) {
                        seen_active = true;
                    }
                    if state == State::Faulted {
                        if let Some((record, _)) = fault {
                            report.outcome = Outcome::Faulted(record);
                            return Ok(report);
                        }
                        // The Fault event carries the details; it follows or precedes.
                        if let Ok(st) = client.status().await {
                            if let Some(f) = st.fault {
                                report.outcome = Outcome::Faulted(f);
                                return Ok(report);
                            }
                        }
                    }
                    if state == State::Idle && (seen_active || tick >= end_tick) && tick > start_tick {
                        report.outcome = if stopping { Outcome::Stopped } else { Outcome::Completed };
                        break;
                    }
                }
                Ok(Event::Fault { counter, record }) => {
                    // The fault took a number of the event counter, which
                    // is no lost sample.
                    if !gaps.seen(counter) {
                        gaps.push(counter);
                        report.lost_samples = gaps.lost() + lagged;
                    }
                    if info.capabilities & Info::CAP_TELEMETRY == 0 {
                        report.outcome = Outcome::Faulted(record);
                        return Ok(report);
                    }
                    // The first fault is the one latched.
                    fault.get_or_insert((record, tokio::time::Instant::now() + fault_grace));
                }
                Ok(Event::Closed(why)) => return Err(Error::Link(why).into()),
                Err(RecvError::Lagged(n)) => {
                    lagged += n;
                    report.lost_samples = gaps.lost() + lagged;
                }
                Err(RecvError::Closed) => {
                    return Err(Error::Link(LinkError::Disconnected("client closed".into())).into())
                }
            },
            // Without telemetry, poll the status instead.
            () = tokio::time::sleep(Duration::from_millis(200)), if info.capabilities & Info::CAP_TELEMETRY == 0 => {
                let st = client.status().await?;
                if matches!(st.state, State::Running | State::RampingDown) {
                    seen_active = true;
                }
                if st.state == State::Idle && (seen_active || st.tick >= end_tick) {
                    report.outcome = if stopping { Outcome::Stopped } else { Outcome::Completed };
                    break;
                }
                if let (State::Faulted, Some(f)) = (st.state, st.fault) {
                    report.outcome = Outcome::Faulted(f);
                    return Ok(report);
                }
            }
        }
    }
    if info.capabilities & Info::CAP_TELEMETRY != 0 {
        // Best effort: the run is over whether or not this is acknowledged.
        let _ = client.subscribe(0).await;
    }
    Ok(report)
}

/// The CSV header of a telemetry recording.
pub const TELEMETRY_CSV_HEADER: &str = "t_s,tick,state,segment,bx_mt,by_mt,bz_mt,ix_a,iy_a,iz_a";

/// What a recording was made of and with: written as `#` comment lines
/// above the CSV header, so that a recording says which script, firmware
/// and protocol it came from and when.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingHeader {
    /// The script, as given on the command line.
    pub script: String,
    /// The program's checksum, as announced at upload.
    pub checksum: u32,
    /// The device's firmware name and version.
    pub firmware: String,
    /// The device's protocol version.
    pub protocol_version: u8,
    /// The device's coil constant per axis, mT/A
    /// (`Info::field_per_current_mt_per_a`): what turns the recorded
    /// currents into the field they make.
    pub mt_per_a: [f32; 3],
    /// When the recording started, UTC, ISO 8601.
    pub started_utc: String,
}

impl RecordingHeader {
    /// The header of a recording of `program` from `script` on the device
    /// described by `info`, started now.
    pub fn new(script: &str, program: &Program, info: &Info) -> RecordingHeader {
        RecordingHeader {
            script: crate::text::printable(script).into_owned(),
            checksum: program.checksum(),
            firmware: crate::text::printable(&format!(
                "{} {}",
                info.firmware, info.firmware_version
            ))
            .into_owned(),
            protocol_version: info.protocol_version,
            mt_per_a: info.field_per_current_mt_per_a,
            started_utc: utc(std::time::SystemTime::now()),
        }
    }

    /// Writes the comment lines and the CSV header.
    pub fn write(&self, out: &mut dyn Write) -> std::io::Result<()> {
        writeln!(out, "# helmsman telemetry recording")?;
        writeln!(out, "# script: {}", self.script)?;
        writeln!(out, "# checksum: 0x{:08x}", self.checksum)?;
        writeln!(out, "# firmware: {}", self.firmware)?;
        writeln!(out, "# protocol: {}", self.protocol_version)?;
        let [kx, ky, kz] = self.mt_per_a;
        writeln!(out, "# coil constants: {kx},{ky},{kz} mT/A (x,y,z)")?;
        writeln!(out, "# started: {}", self.started_utc)?;
        writeln!(out, "{TELEMETRY_CSV_HEADER}")
    }
}

/// `t` as ISO 8601 UTC to the second, e.g. `2026-01-31T12:00:00Z` (a time
/// before 1970 as 1970-01-01T00:00:00Z).
pub fn utc(t: std::time::SystemTime) -> String {
    let secs = t
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Days since 1970-01-01 to a civil date (the proleptic Gregorian
    // calendar, by 400-year eras of 146 097 days).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// Writes `samples` as CSV (header [`TELEMETRY_CSV_HEADER`], after the
/// comment lines of `header`, if any).
pub fn write_telemetry_csv(
    path: &Path,
    header: Option<&RecordingHeader>,
    samples: &[Sample],
) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    match header {
        Some(h) => h.write(&mut out)?,
        None => writeln!(out, "{TELEMETRY_CSV_HEADER}")?,
    }
    for s in samples {
        write_telemetry_row(&mut out, s)?;
    }
    out.flush()
}

/// Writes one sample as a row of the telemetry CSV (without flushing), for
/// recordings written as the samples arrive. Fields and currents are
/// printed as the `f32`s they are, in the shortest form that reads back
/// to the same `f32` (never widened to `f64` first, which would print
/// 0.05 as 0.05000000074505806); times to the microsecond.
pub fn write_telemetry_row(out: &mut dyn Write, s: &Sample) -> std::io::Result<()> {
    let t = &s.telemetry;
    writeln!(
        out,
        "{:.6},{},{:?},{},{},{},{},{},{},{}",
        s.t_s,
        t.tick,
        t.state,
        t.segment.map(|s| s.to_string()).unwrap_or_default(),
        t.setpoint_mt[0],
        t.setpoint_mt[1],
        t.setpoint_mt[2],
        t.current_a[0],
        t.current_a[1],
        t.current_a[2],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_times_are_civil_dates() {
        use std::time::{Duration, UNIX_EPOCH};
        assert_eq!(utc(UNIX_EPOCH), "1970-01-01T00:00:00Z");
        // 2000-02-29 (a leap day of a century divisible by 400), 12:34:56.
        assert_eq!(
            utc(UNIX_EPOCH + Duration::from_secs(951_827_696)),
            "2000-02-29T12:34:56Z"
        );
        assert_eq!(
            utc(UNIX_EPOCH + Duration::from_secs(4_102_444_799)),
            "2099-12-31T23:59:59Z"
        );
    }
}
