//! How faithfully a device will play a program: the waveforms its slew
//! limit reshapes, the durations its tick rounds, the waveforms a telemetry
//! rate aliases, and whether the program fits its store.
//!
//! Reshaping is found by simulation, not by a rule of thumb: every tick of
//! the program goes through the firmware's own sequencer (the target) and
//! limiter (the setpoint), exactly as on the device, starting from zero
//! field. Each segment is judged on its last period (the last tick of a
//! hold or ramp), so the transition from the segment before it is not
//! counted against it, and a waveform the limiter never lets reach its
//! levels is: a ±20 mT 100 Hz square under a 500 mT/s slew limit settles
//! into a 0 to 2.5 mT triangle, and is reported with those numbers.
//!
//! ```
//! use helmsman_host::fidelity::{self, Warning};
//! let text = r#"
//! [[step]]
//! duration = "0.1 s"
//! y = { square = "20 mT", frequency = "100 Hz" }
//! "#;
//! let program = helmsman_host::gait::parse_str(text, "fast.toml").unwrap();
//! let config = helmsman_host::preview::config(None);
//! let report = fidelity::check(&program, &config, None, Some(100), 0.1).unwrap();
//! let Warning::Reshaped { reached_mt, .. } = &report.warnings[0] else { panic!() };
//! assert!(reached_mt[0].abs() < 1e-3 && (reached_mt[1] - 2.5).abs() < 1e-3);
//! ```

use helmsman_firmware::limiter::Limiter;
use helmsman_firmware::preview::Sample;
use helmsman_firmware::sequencer::segment_ticks;
use helmsman_firmware::waveform;
use helmsman_firmware::Config;
use helmsman_protocol::{Axis, Shape, Waveform};

use crate::gait::Program;
use crate::preview::PreviewError;

/// The default tolerance: a reshaping, rounding or shortfall larger than
/// this share of what was asked is reported.
pub const DEFAULT_TOLERANCE: f64 = 0.10;

/// Where a warning's segment is written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Place {
    /// The segment's index in the unrolled program.
    pub segment: usize,
    /// Its label (or its block's name), if any.
    pub label: Option<String>,
    /// Line of the script, from 1.
    pub line: usize,
    /// Column, from 1.
    pub column: usize,
}

/// Something the device will not play as written.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Warning {
    /// The slew limit (or the tick) keeps the setpoint from the target's
    /// levels over the segment's last period.
    Reshaped {
        /// Where.
        place: Place,
        /// The axis, `x`, `y` or `z`.
        axis: &'static str,
        /// The waveform's shape, `square`, `sine`, `ramp` or `hold`.
        shape: &'static str,
        /// Its frequency, Hz (0 for a hold).
        frequency_hz: f32,
        /// The lowest and highest target over the window, mT.
        target_mt: [f32; 2],
        /// The lowest and highest setpoint over the window, mT.
        reached_mt: [f32; 2],
        /// The largest |setpoint - target| over the window, mT.
        peak_error_mt: f32,
        /// The levels' shortfall as a share of the target's scale.
        shortfall: f64,
        /// The slew limit of the axis, mT/s.
        slew_mt_per_s: f32,
    },
    /// The segment's duration is rounded to whole ticks by more than the
    /// tolerance.
    Rounded {
        /// Where.
        place: Place,
        /// The duration written, s.
        written_s: f64,
        /// The duration played, s.
        played_s: f64,
        /// The device's tick rate, Hz.
        tick_hz: u32,
    },
    /// The telemetry rate is at or below twice the waveform's frequency:
    /// a recording aliases it.
    Aliased {
        /// Where.
        place: Place,
        /// The axis.
        axis: &'static str,
        /// The waveform's frequency, Hz.
        frequency_hz: f32,
        /// The telemetry rate, Hz.
        telemetry_hz: u16,
    },
    /// The device's own tick samples a periodic waveform at or below twice
    /// its frequency: it plays another frequency (a constant at a multiple
    /// of half the tick rate).
    TickAliased {
        /// Where.
        place: Place,
        /// The axis.
        axis: &'static str,
        /// The waveform's frequency, Hz.
        frequency_hz: f32,
        /// The device's tick rate, Hz.
        tick_hz: u32,
        /// The frequency the ticks play, Hz: the distance to the nearest
        /// multiple of the tick rate.
        plays_hz: f64,
    },
}

impl Warning {
    /// Where the warning's segment is written.
    pub fn place(&self) -> &Place {
        match self {
            Warning::Reshaped { place, .. }
            | Warning::Rounded { place, .. }
            | Warning::Aliased { place, .. }
            | Warning::TickAliased { place, .. } => place,
        }
    }

    /// The warning as one line, `origin:line:column: warning: ...`.
    pub fn render(&self, origin: &str) -> String {
        let p = self.place();
        let segment = match &p.label {
            Some(l) => format!("segment {} ({l})", p.segment),
            None => format!("segment {}", p.segment),
        };
        let head = format!("{origin}:{}:{}: warning: {segment}", p.line, p.column);
        match self {
            Warning::Reshaped {
                axis,
                shape,
                frequency_hz,
                target_mt,
                reached_mt,
                peak_error_mt,
                shortfall,
                slew_mt_per_s,
                ..
            } => {
                let what = if *frequency_hz > 0.0 {
                    format!("the {frequency_hz} Hz {shape}")
                } else {
                    format!("the {shape}")
                };
                format!(
                    "{head}, {axis}: {what} from {} to {} mT reaches only {} to {} mT under the \
                     {slew_mt_per_s} mT/s slew limit (levels missed by up to {:.0} %, peak error {} mT)",
                    mt(target_mt[0]),
                    mt(target_mt[1]),
                    mt(reached_mt[0]),
                    mt(reached_mt[1]),
                    shortfall * 100.0,
                    mt(*peak_error_mt),
                )
            }
            Warning::Rounded {
                written_s,
                played_s,
                tick_hz,
                ..
            } => format!(
                "{head}: the duration {} s plays as {} s, whole ticks of the {tick_hz} Hz device",
                seconds(*written_s),
                seconds(*played_s)
            ),
            Warning::Aliased {
                axis,
                frequency_hz,
                telemetry_hz,
                ..
            } => {
                let needed = 2.0 * *frequency_hz as f64;
                let fix = if needed < helmsman_protocol::limits::MAX_TELEMETRY_HZ as f64 {
                    format!("record with --telemetry-hz above {needed} Hz")
                } else {
                    "no telemetry rate the protocol allows records it; `preview` shows every tick"
                        .to_owned()
                };
                format!(
                    "{head}, {axis}: the {frequency_hz} Hz waveform is sampled by {telemetry_hz} Hz \
                     telemetry, at or below twice its frequency ({needed} Hz): a recording aliases it; {fix}"
                )
            }
            Warning::TickAliased {
                axis,
                frequency_hz,
                tick_hz,
                plays_hz,
                ..
            } => format!(
                "{head}, {axis}: the {frequency_hz} Hz waveform is sampled by the device's {tick_hz} Hz \
                 tick, at or below twice its frequency: it plays at {} Hz; give the device a tick above \
                 {} Hz, or the waveform a lower frequency",
                short_hz(*plays_hz),
                2.0 * *frequency_hz as f64
            ),
        }
    }
}

/// A frequency for messages: to a thousandth of a hertz, no trailing zeros.
fn short_hz(v: f64) -> String {
    let s = format!("{:.3}", (v * 1000.0).round() / 1000.0);
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// A field for messages: three decimals, without a negative zero.
fn mt(v: f32) -> String {
    let v = (v as f64 * 1000.0).round() / 1000.0;
    format!("{:.3}", if v == 0.0 { 0.0 } else { v })
}

/// A time for messages: to the microsecond, trailing zeros dropped.
fn seconds(s: f64) -> String {
    let t = format!("{s:.6}");
    t.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// What [`check`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Every warning, in program order; one per written line, axis and
    /// kind (a block played many times is reported once).
    pub warnings: Vec<Warning>,
    /// Per warning, how many more segments from the same line had it.
    pub repeats: Vec<usize>,
}

/// Why a program cannot be played at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Refusal {
    /// The device's limits refuse a segment.
    #[error(transparent)]
    Segment(#[from] PreviewError),
    /// More segments than the device stores.
    #[error("the program has {segments} segments; the device stores at most {capacity}")]
    Capacity {
        /// Segments in the program.
        segments: usize,
        /// The device's program capacity.
        capacity: u16,
    },
}

/// Per segment and axis: the window judged, the last `len` ticks of a
/// play, and what happened in it during the latest play.
#[derive(Debug, Clone, Copy)]
struct Window {
    /// Ticks in the window.
    len: u64,
    target: [f32; 2],
    reached: [f32; 2],
    peak_error: f32,
    /// Whether any tick of the window was seen.
    seen: bool,
}

impl Window {
    fn new(len: u64) -> Window {
        Window {
            len,
            target: [f32::INFINITY, f32::NEG_INFINITY],
            reached: [f32::INFINITY, f32::NEG_INFINITY],
            peak_error: 0.0,
            seen: false,
        }
    }

    fn add(&mut self, target: f32, setpoint: f32) {
        self.seen = true;
        self.target = [self.target[0].min(target), self.target[1].max(target)];
        self.reached = [self.reached[0].min(setpoint), self.reached[1].max(setpoint)];
        self.peak_error = self.peak_error.max((setpoint - target).abs());
    }

    /// The shortfall of the reached levels as a share of the target's
    /// scale (its swing, or its largest magnitude for a hold).
    fn shortfall(&self) -> f64 {
        let [tlo, thi] = self.target.map(f64::from);
        let [slo, shi] = self.reached.map(f64::from);
        let miss = (tlo - slo).abs().max((thi - shi).abs());
        let scale = (thi - tlo)
            .max(tlo.abs())
            .max(thi.abs())
            .max(slo.abs())
            .max(shi.abs());
        if scale > 0.0 {
            miss / scale
        } else {
            0.0
        }
    }
}

fn shape_name(w: &Waveform) -> &'static str {
    match w.shape {
        Shape::Constant => "hold",
        Shape::Square { .. } => "square",
        Shape::Sine => "sine",
        Shape::Ramp => "ramp",
    }
}

/// Whether `w` repeats with its frequency (a square or a sine that moves).
fn periodic(w: &Waveform) -> bool {
    matches!(w.shape, Shape::Square { .. } | Shape::Sine)
        && w.frequency_hz > 0.0
        && w.amplitude_mt != 0.0
}

/// Judges a program from its ticks as they are played: fed every tick's
/// target and setpoint by [`check`] or, alongside its rows, by a preview.
pub struct Judge<'p> {
    program: &'p Program,
    config: Config,
    telemetry_hz: Option<u16>,
    tolerance: f64,
    /// Per segment: ticks of one play, and the three axes' windows.
    plays: Vec<(u64, [Window; 3])>,
    /// For [`Judge::observe_sample`]: the segment playing, the tick it
    /// started on and its waveforms.
    playing: Option<(u16, u64, [waveform::Generator; 3])>,
}

impl<'p> Judge<'p> {
    /// A judge of `program` on a device configured with `config`: refused
    /// if the device would refuse it (its limits, or more segments than
    /// `capacity`, when known).
    pub fn new(
        program: &'p Program,
        config: &Config,
        capacity: Option<u16>,
        telemetry_hz: Option<u16>,
        tolerance: f64,
    ) -> Result<Judge<'p>, Refusal> {
        // The device's own checks, made as the preview is set up (its rows
        // are computed lazily: none is here).
        drop(crate::preview::rows(program, *config, None)?);
        if let Some(capacity) = capacity {
            if program.segments.len() > capacity as usize {
                return Err(Refusal::Capacity {
                    segments: program.segments.len(),
                    capacity,
                });
            }
        }
        let config = config.sanitized();
        let plays = program
            .segments
            .iter()
            .map(|s| {
                let play = segment_ticks(s, config.tick_hz);
                let windows = s.axes.map(|w| {
                    let len = if periodic(&w) {
                        let period = (config.tick_hz as f64 / w.frequency_hz as f64)
                            .round()
                            .max(1.0);
                        (period as u64).min(play)
                    } else {
                        1
                    };
                    Window::new(len)
                });
                (play, windows)
            })
            .collect();
        Ok(Judge {
            program,
            config,
            telemetry_hz,
            tolerance,
            plays,
            playing: None,
        })
    }

    /// A tick of the firmware's preview of the program (every tick, in
    /// order, from the first): its target is computed here from the
    /// segment's waveforms, as the device's sequencer computes it.
    pub fn observe_sample(&mut self, s: &Sample) {
        let Some(index) = s.segment else {
            return;
        };
        let tick_hz = self.config.tick_hz;
        let program = self.program;
        let (_, start, gens) = match self.playing {
            Some(p) if p.0 == index => p,
            _ => {
                let Some(seg) = program.segments.get(index as usize) else {
                    return;
                };
                let p = (index, s.tick, waveform::generators(&seg.axes, tick_hz));
                self.playing = Some(p);
                p
            }
        };
        let play = self.plays.get(index as usize).map_or(1, |p| p.0.max(1));
        let n = (s.tick - start) % play;
        self.observe(index as usize, n, waveform::values(&gens, n), s.setpoint_mt);
    }

    /// Tick `n` of a play of segment `index`: what was asked and what the
    /// limiter made of it. A play's window starts afresh, so what counts is
    /// the last play seen.
    pub fn observe(&mut self, index: usize, n: u64, target: [f32; 3], setpoint: [f32; 3]) {
        let Some((play, windows)) = self.plays.get_mut(index) else {
            return;
        };
        for (a, w) in windows.iter_mut().enumerate() {
            let from = play.saturating_sub(w.len);
            if n == from {
                *w = Window::new(w.len);
            }
            if n >= from {
                w.add(target[a], setpoint[a]);
            }
        }
    }

    /// The warnings.
    pub fn finish(self) -> Report {
        let tick_hz = self.config.tick_hz;
        let mut warnings = Vec::new();
        let place = |i: usize| {
            let source = self.program.sources.get(i);
            Place {
                segment: i,
                label: source.and_then(|s| s.label.clone()),
                line: source.map_or(0, |s| s.location.line),
                column: source.map_or(0, |s| s.location.column),
            }
        };
        for (i, (s, (play, windows))) in self.program.segments.iter().zip(&self.plays).enumerate() {
            let written = s.duration_us as f64 / 1e6;
            let played = *play as f64 / tick_hz as f64;
            if (played - written).abs() > self.tolerance * written {
                warnings.push(Warning::Rounded {
                    place: place(i),
                    written_s: written,
                    played_s: played,
                    tick_hz,
                });
            }
            for axis in Axis::ALL {
                let a = axis as usize;
                let (w, win) = (&s.axes[a], &windows[a]);
                let name = axis_name(axis);
                let shortfall = win.shortfall();
                if win.seen && shortfall > self.tolerance {
                    warnings.push(Warning::Reshaped {
                        place: place(i),
                        axis: name,
                        shape: shape_name(w),
                        frequency_hz: if w.shape == Shape::Constant {
                            0.0
                        } else {
                            w.frequency_hz
                        },
                        target_mt: win.target,
                        reached_mt: win.reached,
                        peak_error_mt: win.peak_error,
                        shortfall,
                        slew_mt_per_s: self.config.slew_mt_per_s[a],
                    });
                }
                let tick = f64::from(self.config.tick_hz);
                if periodic(w) && tick <= 2.0 * w.frequency_hz as f64 {
                    let f = w.frequency_hz as f64;
                    warnings.push(Warning::TickAliased {
                        place: place(i),
                        axis: name,
                        frequency_hz: w.frequency_hz,
                        tick_hz: self.config.tick_hz,
                        plays_hz: (f - (f / tick).round() * tick).abs(),
                    });
                }
                if let Some(rate) = self.telemetry_hz {
                    if periodic(w) && rate as f64 <= 2.0 * w.frequency_hz as f64 {
                        warnings.push(Warning::Aliased {
                            place: place(i),
                            axis: name,
                            frequency_hz: w.frequency_hz,
                            telemetry_hz: rate,
                        });
                    }
                }
            }
        }
        dedupe(warnings)
    }
}

/// Checks `program` against a device configured with `config`: refused if
/// the device would refuse it (its limits, or more segments than
/// `capacity`, when known); otherwise every reshaping by the slew limit,
/// rounding of a duration by the tick and aliasing by `telemetry_hz` of
/// more than `tolerance` (a share, e.g. 0.1).
///
/// The ticks are played as the device's sequencer plays them (each play
/// restarts the waveforms' time on its first tick) through the device's
/// limiter. A play that ends on the setpoint the play before it ended on
/// starts the next from the same state, so every later play is the same:
/// they are skipped, and a long repeat costs two plays. Within a hold (all
/// three axes constant), once a tick leaves the limiter's setpoint as it
/// was, every later tick of the play does the same (the setpoint is the
/// limiter's only state, and the target does not change): they are
/// skipped to the play's last, the only tick a hold is judged on, so an
/// hour's hold costs the ticks of its transition.
pub fn check(
    program: &Program,
    config: &Config,
    capacity: Option<u16>,
    telemetry_hz: Option<u16>,
    tolerance: f64,
) -> Result<Report, Refusal> {
    let mut judge = Judge::new(program, config, capacity, telemetry_hz, tolerance)?;
    let config = config.sanitized();
    let mut limiter = Limiter::new(&config);
    for (i, s) in program.segments.iter().enumerate() {
        let play = segment_ticks(s, config.tick_hz);
        let gens = waveform::generators(&s.axes, config.tick_hz);
        let hold = s.axes.iter().all(|w| w.shape == Shape::Constant);
        let mut ended: Option<[f32; 3]> = None;
        for _ in 0..s.repeat.max(1) {
            let mut n = 0;
            while n < play {
                let target = waveform::values(&gens, n);
                let before = limiter.setpoint().map(f32::to_bits);
                let setpoint = limiter.step(target);
                judge.observe(i, n, target, setpoint);
                n += 1;
                if hold && n < play && setpoint.map(f32::to_bits) == before {
                    // At rest: the play's last tick is this one again.
                    judge.observe(i, play - 1, target, setpoint);
                    n = play;
                }
            }
            let end = limiter.setpoint();
            if ended == Some(end) {
                break;
            }
            ended = Some(end);
        }
    }
    Ok(judge.finish())
}

fn axis_name(axis: Axis) -> &'static str {
    match axis {
        Axis::X => "x",
        Axis::Y => "y",
        Axis::Z => "z",
    }
}

/// One warning per written line, axis and kind, in program order, with
/// the count of the others like it.
fn dedupe(mut warnings: Vec<Warning>) -> Report {
    warnings.sort_by_key(|w| w.place().segment);
    let key = |w: &Warning| {
        let p = w.place();
        let (kind, axis) = match w {
            Warning::Reshaped { axis, .. } => (0, *axis),
            Warning::Rounded { .. } => (1, ""),
            Warning::Aliased { axis, .. } => (2, *axis),
            Warning::TickAliased { axis, .. } => (3, *axis),
        };
        (p.line, p.column, kind, axis)
    };
    let mut kept: Vec<Warning> = Vec::new();
    let mut repeats: Vec<usize> = Vec::new();
    let mut seen = std::collections::HashMap::new();
    for w in warnings {
        match seen.get(&key(&w)) {
            Some(&i) => repeats[i] += 1,
            None => {
                seen.insert(key(&w), kept.len());
                kept.push(w);
                repeats.push(0);
            }
        }
    }
    Report {
        warnings: kept,
        repeats,
    }
}

/// A program's warnings as lines, each naming `origin`, the line, the
/// segment and the axis.
pub fn render(report: &Report, origin: &str) -> Vec<String> {
    report
        .warnings
        .iter()
        .zip(&report.repeats)
        .map(|(w, &n)| {
            let mut line = w.render(origin);
            if n > 0 {
                line.push_str(&format!(" (and {n} more segment(s) from this line)"));
            }
            line
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::parse_str;

    fn report(text: &str, telemetry_hz: Option<u16>) -> Report {
        let p = parse_str(text, "t.toml").unwrap();
        check(&p, &crate::preview::config(None), None, telemetry_hz, 0.1).unwrap()
    }

    #[test]
    fn a_fast_square_becomes_a_small_triangle() {
        let r = report(
            "[[step]]\nduration = \"0.1 s\"\ny = { square = \"20 mT\", frequency = \"100 Hz\" }\n",
            None,
        );
        assert_eq!(r.warnings.len(), 1, "{r:?}");
        let Warning::Reshaped {
            axis,
            target_mt,
            reached_mt,
            peak_error_mt,
            ..
        } = &r.warnings[0]
        else {
            panic!("{r:?}")
        };
        assert_eq!(*axis, "y");
        assert_eq!(*target_mt, [-20.0, 20.0]);
        // 5 ms half-periods at 500 mT/s: 2.5 mT up, 2.5 mT down.
        assert!(reached_mt[0].abs() < 1e-3, "{reached_mt:?}");
        assert!((reached_mt[1] - 2.5).abs() < 1e-3, "{reached_mt:?}");
        // The low level asked for at the triangle's top, once the setpoint
        // has taken its first step down (500 mT/s over a 100 us tick).
        assert!(
            (peak_error_mt - (2.5 - 0.05 + 20.0)).abs() < 1e-3,
            "{peak_error_mt}"
        );
        let line = render(&r, "t.toml").remove(0);
        assert!(
            line.starts_with("t.toml:1:1: warning: segment 0, y:"),
            "{line}"
        );
        assert!(line.contains("reaches only 0.000 to 2.500 mT"), "{line}");
    }

    #[test]
    fn judging_the_firmware_preview_finds_what_check_finds() {
        let text = "[[step]]\nduration = \"10 ms\"\nx = \"10 mT\"\n\
                    [[step]]\nduration = \"50 ms\"\nrepeat = 40\nx = { square = \"20 mT\", frequency = \"100 Hz\" }\n\
                    [[step]]\nduration = \"3 ms\"\ny = \"10 mT\"\n";
        let p = parse_str(text, "t.toml").unwrap();
        let config = crate::preview::config(None);
        let checked = check(&p, &config, None, Some(100), 0.1).unwrap();
        let mut judge = Judge::new(&p, &config, None, Some(100), 0.1).unwrap();
        let rows = crate::preview::rows_with(&p, config, Some(10.0), |s| judge.observe_sample(s))
            .unwrap()
            .count();
        assert!(rows > 0);
        assert_eq!(judge.finish(), checked);
        // The square starts from the 5 mT the short hold reached (10 ms at
        // 500 mT/s), so its triangle rides there: 5 to 7.5 mT, not 0 to 2.5.
        let Warning::Reshaped { reached_mt, .. } = &checked.warnings[1] else {
            panic!("{checked:?}")
        };
        assert!(
            (reached_mt[0] - 5.0).abs() < 1e-3 && (reached_mt[1] - 7.5).abs() < 1e-3,
            "{reached_mt:?}"
        );
    }

    #[test]
    fn holds_skipped_at_rest_are_judged_as_every_tick_judges_them() {
        // Holds that come to rest and then last (skipped), holds too short
        // to reach their level (judged on a moving setpoint), a hold right
        // after a square, a slow square (at rest on each level for most of
        // its half-periods) beside a hold, repeats, and the same on a
        // device whose y axis slews five times slower: against the judge
        // fed by the firmware's own preview, which plays every tick.
        let text = "[[step]]\nduration = \"2 s\"\nx = \"10 mT\"\ny = \"-8 mT\"\n\
                    [[step]]\nduration = \"3 ms\"\ny = \"10 mT\"\n\
                    [[step]]\nduration = \"0.3 s\"\nrepeat = 3\nz = \"5 mT\"\n\
                    [[step]]\nduration = \"50 ms\"\ny = { square = \"20 mT\", frequency = \"100 Hz\" }\n\
                    [[step]]\nduration = \"1 s\"\ny = \"20 mT\"\nz = \"-12 mT\"\n\
                    [[step]]\nduration = \"1 s\"\nx = \"3 mT\"\ny = { square = \"5 mT\", frequency = \"2 Hz\" }\n\
                    [[step]]\nduration = \"1 ms\"\nx = \"0 mT\"\n";
        let p = parse_str(text, "t.toml").unwrap();
        let mut slow = crate::preview::config(None);
        slow.slew_mt_per_s[1] = 100.0;
        for config in [crate::preview::config(None), slow.sanitized()] {
            let checked = check(&p, &config, None, None, 0.1).unwrap();
            let mut judge = Judge::new(&p, &config, None, None, 0.1).unwrap();
            let rows = crate::preview::rows_with(&p, config, None, |s| judge.observe_sample(s))
                .unwrap()
                .count();
            // Every tick of the program, and the ramp-down after it.
            let ticks = p.duration_s() * f64::from(config.tick_hz);
            assert!(rows as f64 > ticks, "{rows} rows of {ticks} ticks");
            assert_eq!(judge.finish(), checked, "{config:?}");
            // The 3 ms hold is cut short and says so; the others reach
            // their levels.
            assert!(
                checked
                    .warnings
                    .iter()
                    .any(|w| matches!(w, Warning::Reshaped { place, .. } if place.segment == 1)),
                "{checked:?}"
            );
        }
    }

    #[test]
    fn a_slow_square_reaches_its_levels() {
        let r = report(
            "[[step]]\nduration = \"1 s\"\ny = { square = \"10 mT\", frequency = \"2 Hz\" }\n",
            Some(100),
        );
        assert!(r.warnings.is_empty(), "{r:?}");
    }

    #[test]
    fn a_short_hold_is_cut_short() {
        // 10 ms at 500 mT/s: 5 of the 20 mT.
        let r = report("[[step]]\nduration = \"10 ms\"\nx = \"20 mT\"\n", None);
        let Warning::Reshaped { reached_mt, .. } = &r.warnings[0] else {
            panic!("{r:?}")
        };
        assert!((reached_mt[1] - 5.0).abs() < 1e-3, "{reached_mt:?}");
    }

    #[test]
    fn telemetry_at_twice_the_frequency_aliases() {
        let text = "[[step]]\nduration = \"1 s\"\nz = { sine = \"1 mT\", frequency = \"50 Hz\" }\n";
        let r = report(text, Some(100));
        assert!(
            matches!(
                &r.warnings[..],
                [Warning::Aliased {
                    axis: "z",
                    telemetry_hz: 100,
                    ..
                }]
            ),
            "{r:?}"
        );
        assert!(report(text, Some(101)).warnings.is_empty());
    }

    #[test]
    fn a_tick_at_twice_the_frequency_plays_another_frequency() {
        let at = |tick_hz: u32, text: &str| {
            let p = parse_str(text, "t.toml").unwrap();
            let mut config = crate::preview::config(None);
            config.tick_hz = tick_hz;
            check(&p, &config, None, None, 0.1).unwrap()
        };
        let sine = |hz: u32| {
            format!("[[step]]\nduration = \"1 s\"\nx = {{ sine = \"0.5 mT\", frequency = \"{hz} Hz\" }}\n")
        };
        let plays = |r: &Report| -> Vec<f64> {
            r.warnings
                .iter()
                .filter_map(|w| match w {
                    Warning::TickAliased { plays_hz, .. } => Some(*plays_hz),
                    _ => None,
                })
                .collect()
        };
        // 70 Hz at 100 Hz plays 30 Hz, 100 Hz a constant; 50 Hz stays at
        // 50 Hz, sampled twice a period (a sine of phase 0 at its zeros).
        assert_eq!(plays(&at(100, &sine(70))), [30.0]);
        assert_eq!(plays(&at(100, &sine(100))), [0.0]);
        assert_eq!(plays(&at(100, &sine(50))), [50.0]);
        let r = at(100, &sine(70));
        let line = r.warnings[0].render("t.toml");
        assert!(
            line.contains("sampled by the device's 100 Hz tick") && line.contains("plays at 30 Hz"),
            "{line}"
        );
        // Below half the tick, and at the default tick, no such warning.
        assert!(plays(&at(100, &sine(49))).is_empty());
        assert!(plays(&report(&sine(70), None)).is_empty());
    }

    #[test]
    fn a_duration_below_a_tick_is_rounded() {
        let r = report("[[step]]\nduration = \"30 us\"\nx = \"0 mT\"\n", None);
        assert!(
            matches!(&r.warnings[..], [Warning::Rounded { played_s, .. }] if (*played_s - 1e-4).abs() < 1e-12),
            "{r:?}"
        );
    }

    #[test]
    fn a_block_played_many_times_is_reported_once() {
        let text = "[blocks.b]\n[[blocks.b.segment]]\nduration = \"50 ms\"\nx = { square = \"20 mT\", frequency = \"50 Hz\" }\n\
                    [[step]]\nblock = \"b\"\n[[step]]\nblock = \"b\"\n";
        let r = report(text, None);
        assert_eq!(r.warnings.len(), 1, "{r:?}");
        assert_eq!(r.repeats, [1]);
    }

    #[test]
    fn more_segments_than_the_device_stores_are_refused() {
        let p = parse_str(
            "[[step]]\nduration = \"1 s\"\n[[step]]\nduration = \"1 s\"\n",
            "t",
        )
        .unwrap();
        let e = check(&p, &crate::preview::config(None), Some(1), None, 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the program has 2 segments; the device stores at most 1"
        );
    }
}
