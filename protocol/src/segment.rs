//! Program segments and the program checksum.

use serde::{Deserialize, Serialize};

use crate::limits::{MAX_REPEAT, MAX_SEGMENT_US};
use crate::message::{Field, NackReason};
use crate::waveform::{check_axes, Waveform};

/// One step of a stored program: a waveform per axis for a duration, played
/// `repeat` times. Each play restarts the waveforms' time at zero on the same
/// tick for all three axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Length of one play in microseconds, `1..=MAX_SEGMENT_US`. The device
    /// rounds it to the nearest whole tick (at least one).
    pub duration_us: u32,
    /// Number of plays, `1..=MAX_REPEAT`.
    pub repeat: u16,
    /// The waveforms of x, y and z.
    pub axes: [Waveform; 3],
}

impl Segment {
    /// Checks duration, repeat count and all three waveforms against the
    /// rig's hard limits. A segment refused here is refused by the device too.
    pub fn check(&self) -> Result<(), NackReason> {
        if self.duration_us == 0 || self.duration_us > MAX_SEGMENT_US {
            return Err(NackReason::InvalidValue {
                field: Field::Duration,
                axis: None,
            });
        }
        if self.repeat == 0 || self.repeat > MAX_REPEAT {
            return Err(NackReason::InvalidValue {
                field: Field::Repeat,
                axis: None,
            });
        }
        check_axes(&self.axes)
    }
}

/// The CRC-32 used for frames and for program checksums (CRC-32/ISO-HDLC:
/// poly 0x04C11DB7, init 0xFFFFFFFF, reflected in and out, xorout 0xFFFFFFFF,
/// check value 0xCBF43926 for `"123456789"`).
pub const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Largest postcard encoding of a [`Segment`], in bytes.
pub const MAX_SEGMENT_ENCODED_LEN: usize = 5 + 3 + 3 * (1 + 4 + 4 * 4);

/// Incremental program checksum: CRC-32 over the postcard encodings of the
/// segments, in index order, concatenated.
pub struct ProgramChecksum {
    digest: crc::Digest<'static, u32>,
}

impl ProgramChecksum {
    /// Starts an empty checksum.
    pub fn new() -> Self {
        ProgramChecksum {
            digest: CRC32.digest(),
        }
    }

    /// Adds the next segment.
    pub fn update(&mut self, segment: &Segment) {
        let mut buf = [0u8; MAX_SEGMENT_ENCODED_LEN];
        // A segment always fits the buffer (its largest encoding is
        // MAX_SEGMENT_ENCODED_LEN); an error here would be a bug in that bound,
        // and hashing an empty slice then makes the commit fail, not panic.
        let bytes = postcard::to_slice(segment, &mut buf)
            .map(|b| &*b)
            .unwrap_or(&[]);
        self.digest.update(bytes);
    }

    /// The checksum of all segments added so far.
    pub fn finish(self) -> u32 {
        self.digest.finalize()
    }
}

impl Default for ProgramChecksum {
    fn default() -> Self {
        Self::new()
    }
}

/// The checksum of a whole program, as sent in `ProgramBegin`.
pub fn program_checksum<'a>(segments: impl IntoIterator<Item = &'a Segment>) -> u32 {
    let mut sum = ProgramChecksum::new();
    for s in segments {
        sum.update(s);
    }
    sum.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::waveform::Shape;

    #[test]
    fn crc_parameters_match_the_catalogue() {
        assert_eq!(CRC32.checksum(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn largest_segment_fits_the_stated_bound() {
        let w = Waveform {
            shape: Shape::Square { duty: 0.5 },
            amplitude_mt: 1.0,
            offset_mt: 1.0,
            frequency_hz: 1.0,
            phase_deg: 1.0,
        };
        let s = Segment {
            duration_us: u32::MAX,
            repeat: u16::MAX,
            axes: [w; 3],
        };
        let mut buf = [0u8; 128];
        let n = postcard::to_slice(&s, &mut buf).unwrap().len();
        assert_eq!(n, MAX_SEGMENT_ENCODED_LEN);
    }

    #[test]
    fn segment_values_are_checked() {
        let ok = Segment {
            duration_us: 500_000,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        assert!(ok.check().is_ok());
        let field = |s: Segment| match s.check() {
            Err(NackReason::InvalidValue { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(Segment {
                duration_us: 0,
                ..ok
            }),
            Field::Duration
        );
        assert_eq!(field(Segment { repeat: 0, ..ok }), Field::Repeat);
        assert_eq!(
            field(Segment {
                repeat: MAX_REPEAT + 1,
                ..ok
            }),
            Field::Repeat
        );
    }

    #[test]
    fn duration_and_repeat_are_accepted_at_both_ends_of_their_ranges() {
        let ok = Segment {
            duration_us: 1,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        assert_eq!(ok.check(), Ok(()));
        let longest = Segment {
            duration_us: MAX_SEGMENT_US,
            repeat: MAX_REPEAT,
            ..ok
        };
        assert_eq!(longest.check(), Ok(()));
        assert_eq!(
            Segment {
                duration_us: MAX_SEGMENT_US + 1,
                ..ok
            }
            .check(),
            Err(NackReason::InvalidValue {
                field: Field::Duration,
                axis: None
            })
        );
        // A segment's waveforms are checked against the hard limits.
        let mut over = ok;
        over.axes[2] = Waveform::constant(15.5);
        assert!(matches!(
            over.check(),
            Err(NackReason::LimitExceeded {
                axis: crate::Axis::Z,
                ..
            })
        ));
    }

    #[test]
    fn checksum_depends_on_order() {
        let a = Segment {
            duration_us: 1,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        let b = Segment {
            duration_us: 2,
            ..a
        };
        assert_ne!(program_checksum([&a, &b]), program_checksum([&b, &a]));
    }
}
