//! Offline, exact per-tick setpoints of a program, through the same
//! sequencer and limiter the device runs: what `helmsman preview` plots.
//!
//! Tick 0 of a preview is the tick the program starts on the device
//! (`Run` with `Start::Now` starts on the first tick after it is received;
//! with `Start::AtTick(t)`, on `t`). The preview assumes the device starts
//! from zero field, as it does from idle, and ends on the first tick after
//! the program at which the ramp-down has reached zero.
//!
//! ```
//! use helmsman_firmware::{preview::Preview, Config};
//! use helmsman_protocol::{Segment, Waveform};
//!
//! let ramp = Segment {
//!     duration_us: 750_000,
//!     repeat: 1,
//!     axes: [Waveform::ZERO, Waveform::ramp(0.0, 25.0, 0.75), Waveform::ZERO],
//! };
//! let samples = Preview::new(Config::default(), core::slice::from_ref(&ramp)).unwrap();
//! let last = samples.last().unwrap();
//! assert_eq!(last.setpoint_mt, [0.0; 3]);
//! ```

use helmsman_protocol::{Field, NackReason, Segment};

use crate::config::Config;
use crate::limiter::{self, Limiter};
use crate::sequencer::{Sequencer, Step};

/// One tick of a preview.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Ticks since the program's start.
    pub tick: u64,
    /// The segment playing, `None` during the final ramp-down.
    pub segment: Option<u16>,
    /// Field setpoint after limits and slew, mT.
    pub setpoint_mt: [f32; 3],
    /// Current setpoint, A.
    pub current_ref_a: [f32; 3],
}

/// An iterator over the [`Sample`]s of a program, one per tick.
pub struct Preview<'a> {
    config: Config,
    program: &'a [Segment],
    sequencer: Sequencer,
    limiter: Limiter,
    /// Amperes per millitesla of each axis, `1 / mt_per_a` taken once as
    /// the device takes it, so that the current references agree exactly.
    a_per_mt: [f32; 3],
    tick: u64,
    finished: bool,
    done: bool,
}

impl<'a> Preview<'a> {
    /// A preview of `program` on a device configured with `config`.
    ///
    /// Every segment is checked as the device checks it; the first refusal
    /// is returned with its segment index. An empty program is refused as
    /// the device refuses it (`InvalidValue` of the segment count), and one
    /// of more than `u16::MAX` segments, which no device can be sent, as
    /// `ProgramTooLarge` at index `u16::MAX`, the first segment beyond.
    pub fn new(config: Config, program: &'a [Segment]) -> Result<Self, (u16, NackReason)> {
        let config = config.sanitized();
        if program.is_empty() {
            return Err((
                0,
                NackReason::InvalidValue {
                    field: Field::SegmentCount,
                    axis: None,
                },
            ));
        }
        // No message carries a count above `u16::MAX`, and no segment index
        // past it: the first segment beyond is refused by its index.
        if program.len() > usize::from(u16::MAX) {
            return Err((u16::MAX, NackReason::ProgramTooLarge { capacity: u16::MAX }));
        }
        for (i, s) in program.iter().enumerate() {
            limiter::check_segment(&config, s).map_err(|r| (i as u16, r))?;
        }
        let mut sequencer = Sequencer::new(config.tick_hz);
        sequencer.arm(Some(0));
        Ok(Preview {
            limiter: Limiter::new(&config),
            a_per_mt: config.coils.map(|c| 1.0 / c.mt_per_a),
            config,
            program,
            sequencer,
            tick: 0,
            finished: false,
            done: false,
        })
    }

    /// The configuration the preview runs (sanitized).
    pub fn config(&self) -> &Config {
        &self.config
    }
}

impl Iterator for Preview<'_> {
    type Item = Sample;

    fn next(&mut self) -> Option<Sample> {
        if self.done {
            return None;
        }
        let mut segment = None;
        let target = if self.finished {
            [0.0; 3]
        } else {
            match self.sequencer.step(self.tick, self.program) {
                Step::Playing { index, target_mt } => {
                    segment = Some(index);
                    target_mt
                }
                Step::Finished | Step::Waiting => {
                    self.finished = true;
                    [0.0; 3]
                }
            }
        };
        let setpoint = self.limiter.step(target);
        if self.finished && self.limiter.is_zero() {
            self.done = true;
        }
        let mut current = [0f32; 3];
        for ((c, s), a_per_mt) in current.iter_mut().zip(setpoint).zip(self.a_per_mt) {
            *c = s * a_per_mt;
        }
        let sample = Sample {
            tick: self.tick,
            segment,
            setpoint_mt: setpoint,
            current_ref_a: current,
        };
        self.tick = self.tick.saturating_add(1);
        Some(sample)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use helmsman_protocol::Waveform;
    use std::vec;

    /// `n` segments of one tick each, at zero field.
    fn one_tick_segments(n: usize) -> std::vec::Vec<Segment> {
        let s = Segment {
            duration_us: 100,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        vec![s; n]
    }

    #[test]
    fn the_longest_program_a_device_can_be_sent_ends() {
        let p = one_tick_segments(u16::MAX as usize);
        let preview = Preview::new(Config::default(), &p).unwrap();
        // One sample per segment, then the tick that finds the end at zero.
        let (n, last) = preview.fold((0u64, None), |(n, _), s| (n + 1, Some(s)));
        assert_eq!(n, u64::from(u16::MAX) + 1);
        assert_eq!(last.map(|s| s.segment), Some(None));
    }

    #[test]
    fn a_program_longer_than_a_segment_count_can_say_is_refused() {
        // Segment 65535 would have an index no message carries, and the
        // sequencer could not step past it.
        let p = one_tick_segments(u16::MAX as usize + 1);
        assert_eq!(
            Preview::new(Config::default(), &p).err(),
            Some((u16::MAX, NackReason::ProgramTooLarge { capacity: u16::MAX }))
        );
    }
}
