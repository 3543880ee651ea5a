//! The exact per-tick setpoints of a program, computed by the firmware core
//! linked into the host (`helmsman_firmware::preview`): the same sequencer
//! and slew limiter the device runs, so a preview is what the device will
//! command, tick for tick.

use std::io::Write;

use helmsman_firmware::preview::{Preview, Sample};
use helmsman_firmware::Config;
use helmsman_protocol::{Info, NackReason};

use crate::explain;
use crate::gait::Program;

/// One row of a preview: time from the program's start and the setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Device tick from the program's start.
    pub tick: u64,
    /// Seconds from the program's start (`tick / tick_hz`).
    pub t_s: f64,
    /// Field setpoint per axis after limits and slew, mT.
    pub setpoint_mt: [f32; 3],
}

/// Why a preview could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PreviewError {
    /// The device configuration refuses a segment (e.g. a device with lower
    /// limits than the rig's, or a slew limit a sine exceeds).
    #[error("segment {index} ({location}): {}", explain::nack(.reason))]
    Refused {
        /// The segment's index in the program.
        index: u16,
        /// Where the segment is written, `line:column`.
        location: String,
        /// Why.
        reason: NackReason,
    },
}

/// The device configuration a preview runs: the firmware's default (the
/// reference rig), or the one a connected device describes in its `Info`.
pub fn config(info: Option<&Info>) -> Config {
    let mut c = Config::default();
    if let Some(info) = info {
        c.tick_hz = info.tick_hz;
        c.limits_mt = info.limits_mt;
        c.slew_mt_per_s = info.slew_mt_per_s;
        c.magnitude_limit_mt = info.magnitude_limit_mt;
        c.watchdog_ms = info.watchdog_ms;
    }
    c.sanitized()
}

/// Every tick of `program` on a device configured with `config`, down-sampled
/// to `rate_hz` (`None`: every tick). Down-sampling picks ticks, it never
/// interpolates: each row is a tick the device plays, and the last tick (zero
/// field after the ramp-down) is always included.
pub fn preview(
    program: &Program,
    config: Config,
    rate_hz: Option<f64>,
) -> Result<Vec<Row>, PreviewError> {
    rows(program, config, rate_hz).map(Iterator::collect)
}

/// The rows of [`preview`] one at a time, computed as they are taken: a
/// long program's preview is written in constant memory, and a reader that
/// stops early (`| head`) stops the computation.
pub fn rows(
    program: &Program,
    config: Config,
    rate_hz: Option<f64>,
) -> Result<impl Iterator<Item = Row> + '_, PreviewError> {
    rows_with(program, config, rate_hz, |_| {})
}

/// [`rows`], showing every tick's [`Sample`] (kept or not) to `inspect` as
/// it is computed: e.g. a [`crate::fidelity::Judge`] judging the program
/// from the same pass.
pub fn rows_with<'a>(
    program: &'a Program,
    config: Config,
    rate_hz: Option<f64>,
    mut inspect: impl FnMut(&Sample) + 'a,
) -> Result<impl Iterator<Item = Row> + 'a, PreviewError> {
    let tick_hz = config.tick_hz as f64;
    let mut samples = Preview::new(config, &program.segments).map_err(|(index, reason)| {
        let location = program
            .sources
            .get(index as usize)
            .map(|s| format!("line {}:{}", s.location.line, s.location.column))
            .unwrap_or_default();
        PreviewError::Refused {
            index,
            location,
            reason,
        }
    })?;
    let keep = move |tick: u64| match rate_hz {
        Some(rate) if rate > 0.0 && rate < tick_hz => {
            // A row whenever the down-sampled clock advances.
            tick == 0
                || (tick as f64 * rate / tick_hz).floor()
                    > ((tick - 1) as f64 * rate / tick_hz).floor()
        }
        _ => true,
    };
    // The last tick not kept, held back until it is known to be the end.
    let mut last = None;
    let mut done = false;
    Ok(std::iter::from_fn(move || {
        while !done {
            let Some(s) = samples.next() else {
                done = true;
                break;
            };
            inspect(&s);
            let row = Row {
                tick: s.tick,
                t_s: s.tick as f64 / tick_hz,
                setpoint_mt: s.setpoint_mt,
            };
            if keep(s.tick) {
                last = None;
                return Some(row);
            }
            last = Some(row);
        }
        last.take()
    }))
}

/// The CSV header of a preview.
pub const CSV_HEADER: &str = "t_s,bx_mt,by_mt,bz_mt";

/// Writes `rows` as CSV with [`CSV_HEADER`]. Times are printed with enough
/// digits to tell ticks apart at up to 1 MHz; fields in full `f32` precision.
pub fn write_csv<'r>(
    out: &mut dyn Write,
    rows: impl IntoIterator<Item = &'r Row>,
) -> std::io::Result<()> {
    write_csv_rows(out, rows.into_iter().copied())
}

/// [`write_csv`] of rows taken one at a time, e.g. from [`rows`].
pub fn write_csv_rows(out: &mut dyn Write, rows: impl Iterator<Item = Row>) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for r in rows {
        writeln!(
            out,
            "{:.6},{},{},{}",
            r.t_s, r.setpoint_mt[0], r.setpoint_mt[1], r.setpoint_mt[2]
        )?;
    }
    out.flush()
}
