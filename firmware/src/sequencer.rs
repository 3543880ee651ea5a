//! The sequencer: plays a program of segments against the device tick.
//!
//! It does not own the segments (the device's program store does, and
//! [`crate::preview`] plays a host slice), so it is handed them on every
//! step. Segment `k` of a program started on tick `s` starts on tick `s`
//! plus the whole-tick durations of the plays before it: the timeline is
//! exact, not accumulated from rounded times. Each play restarts the three
//! waveforms' time at zero on the same tick.

use helmsman_protocol::Segment;

use crate::waveform::{self, Generator};

/// A segment's duration in whole ticks: `duration_us` rounded to the
/// nearest tick, at least one.
pub fn segment_ticks(segment: &Segment, tick_hz: u32) -> u64 {
    let t = (segment.duration_us as u64 * tick_hz as u64 + 500_000) / 1_000_000;
    t.max(1)
}

/// What the sequencer does on a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// Not started yet (armed for a later tick) or not armed.
    Waiting,
    /// Playing segment `index`; `target_mt` is the waveforms' value.
    Playing {
        /// Index of the segment playing.
        index: u16,
        /// The field the segment asks for on this tick, before limiting.
        target_mt: [f32; 3],
    },
    /// The last play of the last segment has ended.
    Finished,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    /// Starts on `start`, or on the first tick stepped if `None`.
    Armed {
        start: Option<u64>,
    },
    Playing {
        index: u16,
        /// Plays of this segment completed.
        plays: u16,
        /// Tick on which the current play started.
        play_start: u64,
        /// Length of one play in ticks.
        ticks: u64,
        gens: [Generator; 3],
    },
    Finished,
}

/// Plays a program, one tick at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sequencer {
    state: State,
    tick_hz: u32,
}

impl Sequencer {
    /// An idle sequencer for a control rate of `tick_hz`.
    pub fn new(tick_hz: u32) -> Sequencer {
        Sequencer {
            state: State::Idle,
            tick_hz: tick_hz.max(1),
        }
    }

    /// Arms the program to start on tick `start`, or on the first tick
    /// stepped if `None`.
    pub fn arm(&mut self, start: Option<u64>) {
        self.state = State::Armed { start };
    }

    /// Forgets the program: back to idle.
    pub fn cancel(&mut self) {
        self.state = State::Idle;
    }

    /// Whether a program is armed and waiting for its start tick.
    pub fn is_armed(&self) -> bool {
        matches!(self.state, State::Armed { .. })
    }

    /// Whether a program is playing.
    pub fn is_playing(&self) -> bool {
        matches!(self.state, State::Playing { .. })
    }

    /// The segment playing, if any.
    pub fn segment(&self) -> Option<u16> {
        match self.state {
            State::Playing { index, .. } => Some(index),
            _ => None,
        }
    }

    fn start_segment(&mut self, program: &[Segment], index: u16, at: u64) -> bool {
        match program.get(index as usize) {
            Some(seg) => {
                self.state = State::Playing {
                    index,
                    plays: 0,
                    play_start: at,
                    ticks: segment_ticks(seg, self.tick_hz),
                    gens: waveform::generators(&seg.axes, self.tick_hz),
                };
                true
            }
            None => {
                self.state = State::Finished;
                false
            }
        }
    }

    /// Advances to tick `now` and returns what to output.
    ///
    /// Called on every tick, each call does a bounded amount of work: at
    /// most [`MAX_ADVANCES`] play or segment boundaries are crossed per call
    /// (every play lasts at least one tick, so a caller that steps every
    /// tick crosses at most one).
    #[inline]
    pub fn step(&mut self, now: u64, program: &[Segment]) -> Step {
        if let State::Armed { start } = self.state {
            let start = start.unwrap_or(now);
            if now < start {
                return Step::Waiting;
            }
            self.start_segment(program, 0, start);
        }
        for _ in 0..MAX_ADVANCES {
            let State::Playing {
                index,
                plays,
                play_start,
                ticks,
                ref gens,
            } = self.state
            else {
                break;
            };
            let elapsed = now.saturating_sub(play_start);
            if elapsed < ticks {
                // Read in place: this is every tick's path, and the three
                // generators are copied only into the next play's state.
                return Step::Playing {
                    index,
                    target_mt: waveform::values(gens, elapsed),
                };
            }
            let end = play_start.saturating_add(ticks);
            let repeat = program.get(index as usize).map_or(1, |s| s.repeat);
            let plays = plays.saturating_add(1);
            if plays < repeat {
                self.state = State::Playing {
                    index,
                    plays,
                    play_start: end,
                    ticks,
                    gens: *gens,
                };
            } else {
                self.start_segment(program, index.saturating_add(1), end);
            }
        }
        match self.state {
            // More boundaries than one call may cross: hold the segment's
            // last value until the next call catches up.
            State::Playing {
                index, ticks, gens, ..
            } => Step::Playing {
                index,
                target_mt: waveform::values(&gens, ticks.saturating_sub(1)),
            },
            State::Finished => Step::Finished,
            State::Idle | State::Armed { .. } => Step::Waiting,
        }
    }
}

/// Most play or segment boundaries crossed by one [`Sequencer::step`].
pub const MAX_ADVANCES: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::Waveform;

    fn seg(duration_us: u32, repeat: u16, x: Waveform) -> Segment {
        Segment {
            duration_us,
            repeat,
            axes: [x, Waveform::ZERO, Waveform::ZERO],
        }
    }

    #[test]
    fn durations_round_to_the_nearest_tick() {
        let s = |us| segment_ticks(&seg(us, 1, Waveform::ZERO), 10_000);
        assert_eq!(s(1), 1);
        assert_eq!(s(149), 1);
        assert_eq!(s(150), 2);
        assert_eq!(s(750_000), 7_500);
        assert_eq!(s(u32::MAX), 42_949_673);
    }

    #[test]
    fn plays_segments_and_repeats_on_an_exact_timeline() {
        let program = [
            seg(1_000, 2, Waveform::constant(1.0)), // ticks 100..120
            seg(500, 1, Waveform::ramp(0.0, 5.0, 0.0005)), // ticks 120..125
            seg(200, 3, Waveform::constant(3.0)),   // ticks 125..131
        ];
        let mut s = Sequencer::new(10_000);
        s.arm(Some(100));
        assert_eq!(s.step(99, &program), Step::Waiting);
        let mut seen = [0usize; 3];
        let mut ramp_restarts = 0;
        let mut last = None;
        for now in 100..131 {
            match s.step(now, &program) {
                Step::Playing { index, target_mt } => {
                    seen[index as usize] += 1;
                    if index == 1 && target_mt[0] == 0.0 {
                        ramp_restarts += 1;
                    }
                    last = Some(target_mt[0]);
                }
                other => panic!("tick {now}: {other:?}"),
            }
        }
        assert_eq!(seen, [20, 5, 6]);
        assert_eq!(ramp_restarts, 1);
        assert_eq!(last, Some(3.0));
        assert_eq!(s.step(131, &program), Step::Finished);
    }

    #[test]
    fn each_repeat_restarts_the_waveform_time() {
        let program = [seg(300, 3, Waveform::ramp(0.0, 3.0, 0.0003))];
        let mut s = Sequencer::new(10_000);
        s.arm(None);
        let mut values = [0f32; 9];
        for (n, v) in values.iter_mut().enumerate() {
            if let Step::Playing { target_mt, .. } = s.step(50 + n as u64, &program) {
                *v = target_mt[0];
            }
        }
        let expected = [0.0, 1.0, 2.0, 0.0, 1.0, 2.0, 0.0, 1.0, 2.0];
        for (v, e) in values.iter().zip(expected) {
            assert!((v - e).abs() < 1e-6, "{values:?}");
        }
    }

    #[test]
    fn armed_until_the_start_tick_then_playing_until_cancelled() {
        let program = [seg(1_000, 1, Waveform::constant(1.0))];
        let mut s = Sequencer::new(10_000);
        assert!(!s.is_armed() && !s.is_playing());
        s.arm(Some(10));
        assert!(s.is_armed() && !s.is_playing());
        assert_eq!(s.step(9, &program), Step::Waiting);
        assert!(s.is_armed());
        assert!(matches!(
            s.step(10, &program),
            Step::Playing { index: 0, .. }
        ));
        assert!(!s.is_armed() && s.is_playing());
        assert_eq!(s.segment(), Some(0));
        s.cancel();
        assert!(!s.is_armed() && !s.is_playing());
        assert_eq!((s.segment(), s.step(11, &program)), (None, Step::Waiting));
    }

    #[test]
    fn empty_program_finishes_and_skipped_ticks_are_bounded() {
        let mut s = Sequencer::new(10_000);
        s.arm(None);
        assert_eq!(s.step(0, &[]), Step::Finished);
        // One-tick segments, repeated many times, and a caller that jumps
        // far ahead: the call returns after a bounded number of crossings.
        let program = [seg(100, 10_000, Waveform::constant(2.0))];
        s.arm(Some(0));
        assert!(matches!(
            s.step(u64::MAX, &program),
            Step::Playing { index: 0, .. }
        ));
    }
}
