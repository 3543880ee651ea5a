//! Gait scripts: TOML files of timed segments with per-axis waveforms, units
//! written in the text, named blocks, repeats, and fields given in the global
//! frame or in the robot's body frame. The format is described in
//! `docs/gait-scripts.md`.
//!
//! [`parse_str`] turns a script into a [`Program`]: the
//! [`helmsman_protocol::Segment`]s to upload, each checked with
//! [`Segment::check`] (the same check the device makes), plus where each
//! segment came from. This crate does no I/O beyond [`parse_file`], and has
//! no serial port and no async runtime, so the simulator links it without
//! the host's CLI. The host re-exports it as `helmsman_host::gait`.
//!
//! ```
//! let text = r#"
//! name = "hold"
//! [[step]]
//! duration = "0.5 s"
//! y = "24 mT"
//! "#;
//! let program = helmsman_gait::parse_str(text, "hold.toml").unwrap();
//! assert_eq!(program.segments.len(), 1);
//! assert_eq!(program.peak_mt(), [0.0, 24.0, 0.0]);
//!
//! let err = helmsman_gait::parse_str(&text.replace("24 mT", "25.1 mT"), "hold.toml")
//!     .unwrap_err();
//! assert!(err.to_string().starts_with("hold.toml:5:5: field limit exceeded on y"));
//! ```

mod compile;
mod error;
pub mod explain;
mod frame;
mod schema;
pub mod text;
pub mod units;

use std::path::Path;

use helmsman_protocol::{Segment, Shape, Waveform};

pub use error::{Diagnostic, GaitError, Location};

/// Most segments one script may expand to, after blocks and repeats are
/// unrolled. Far above any device's program capacity; it only stops a typo
/// in a repeat count from allocating without bound.
pub const MAX_SEGMENTS: usize = 4096;

/// The largest script file read, in bytes: room for [`MAX_SEGMENTS`]
/// segments written out one by one with three waveform tables each. It
/// bounds the memory (about 80 times the text, at worst, while TOML is
/// read) and the time a wrong file (a log, a device) can take.
pub const MAX_SCRIPT_BYTES: u64 = 2 << 20;

/// A parsed and checked gait script, ready to upload.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The script's `name`, or its origin when it has none.
    pub name: String,
    /// The script's `description` (may be empty).
    pub description: String,
    /// The segments, in the global frame, in play order.
    pub segments: Vec<Segment>,
    /// Where each segment came from, index for index with `segments`.
    pub sources: Vec<SegmentSource>,
}

/// Where a segment of a [`Program`] came from.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSource {
    /// The segment's `label`, or the name of the block it belongs to.
    pub label: Option<String>,
    /// Where the segment is written.
    pub location: Location,
    /// The robot heading in force for this segment, in degrees.
    pub heading_deg: f64,
}

impl Program {
    /// Total playing time in seconds (each segment's duration times its
    /// repeats; the device rounds each duration to whole ticks).
    pub fn duration_s(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.duration_us as f64 * s.repeat as f64 / 1e6)
            .sum()
    }

    /// The largest |B| each axis reaches, in mT (x, y, z): of a ramp longer
    /// than its segment, the value it has got to when the segment ends.
    pub fn peak_mt(&self) -> [f32; 3] {
        let mut peak = [0.0f32; 3];
        for s in &self.segments {
            for (p, w) in peak.iter_mut().zip(&s.axes) {
                *p = p.max(reached_mt(w, s.duration_us));
            }
        }
        peak
    }

    /// The checksum announced when uploading this program.
    pub fn checksum(&self) -> u32 {
        helmsman_protocol::segment::program_checksum(&self.segments)
    }

    /// The index of the segment playing at `t_s` seconds from the start
    /// (ignoring the device's rounding to ticks), or `None` past the end.
    pub fn segment_at(&self, t_s: f64) -> Option<usize> {
        let mut end = 0.0;
        for (i, s) in self.segments.iter().enumerate() {
            end += s.duration_us as f64 * s.repeat as f64 / 1e6;
            if t_s < end {
                return Some(i);
            }
        }
        None
    }
}

/// The largest |B| `w` reaches within a segment of `duration_us`. Only a
/// ramp can be cut short: each play starts it again at `from`, so one that
/// is longer than its segment never gets to `to`.
fn reached_mt(w: &Waveform, duration_us: u32) -> f32 {
    if w.shape != Shape::Ramp {
        return w.peak_mt();
    }
    let played = (duration_us as f64 / 1e6 * w.frequency_hz as f64).min(1.0);
    let end = w.offset_mt as f64 + w.amplitude_mt as f64 * played;
    (w.offset_mt.abs() as f64).max(end.abs()) as f32
}

/// Parses and checks a script. `origin` names it in error messages (usually
/// the file name).
pub fn parse_str(text: &str, origin: &str) -> Result<Program, GaitError> {
    compile::compile(text, origin)
}

/// Reads and parses the script at `path`. A file of more than
/// [`MAX_SCRIPT_BYTES`] is refused without being read to its end.
pub fn parse_file(path: &Path) -> Result<Program, GaitError> {
    let text = read_file(path)?;
    parse_str(&text, &path.display().to_string())
}

/// Reads the text of the script at `path` (for a caller that fills in a
/// template before parsing it): a file of more than [`MAX_SCRIPT_BYTES`]
/// is refused without being read to its end, and one that is not UTF-8
/// text is refused.
pub fn read_file(path: &Path) -> Result<String, GaitError> {
    use std::io::Read;
    let origin = path.display().to_string();
    let refuse_at = |location: Location, message: String, limit: Option<String>| GaitError {
        diagnostics: vec![Diagnostic {
            origin: origin.clone(),
            location,
            message,
            limit,
        }],
    };
    // A file that cannot be read or is too large has no place in it to
    // point at: its start is named.
    let refuse = |message, limit| refuse_at(Location { line: 1, column: 1 }, message, limit);
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_SCRIPT_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| refuse(format!("cannot read the script: {e}"), None))?;
    if bytes.len() as u64 > MAX_SCRIPT_BYTES {
        return Err(refuse(
            format!(
                "the file is larger than {} MiB, more than any gait script; is it the right file?",
                MAX_SCRIPT_BYTES >> 20
            ),
            Some(format!("MAX_SCRIPT_BYTES = {MAX_SCRIPT_BYTES}")),
        ));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let (line, column) = text::position_of_byte(e.as_bytes(), at);
        refuse_at(
            Location { line, column },
            format!("the file is not UTF-8 text (byte {at} is not); a gait script is TOML"),
            None,
        )
    })?;
    Ok(text)
}
