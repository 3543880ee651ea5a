//! From the TOML text to checked protocol segments.

use std::ops::Range;

use helmsman_protocol::limits::{MAX_FREQUENCY_HZ, MAX_PHASE_DEG, MAX_REPEAT, MIN_FREQUENCY_HZ};
use helmsman_protocol::{Axis, Field, NackReason, Segment, Shape, Waveform};
use toml::{Spanned, Value};

use super::error::{Diagnostic, GaitError, Location};
use super::schema::{unknown_keys, AxisSpec, AxisTable, Keys, Raw, Script, Step};
use super::units::{self, Kind};
use super::{frame, Program, SegmentSource, MAX_SEGMENTS};
use crate::{explain, text};

/// The state of one compilation: the text, for locating spans, and the
/// problems found so far.
struct Ctx<'a> {
    text: &'a str,
    origin: &'a str,
    errors: Vec<Diagnostic>,
    /// Byte offset of the start of each line: a location is then found
    /// without scanning the text from its start, which for every segment of
    /// a long script would take time quadratic in its length.
    line_starts: Vec<usize>,
}

impl Ctx<'_> {
    /// The line and column of byte `offset`.
    fn location(&self, offset: usize) -> Location {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_starts.partition_point(|&s| s <= offset).max(1);
        let start = self.line_starts[line - 1];
        Location {
            line,
            column: self.text[start..offset].chars().count() + 1,
        }
    }

    /// A diagnostic at `span`.
    fn diag(&self, span: Range<usize>, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            origin: self.origin.to_owned(),
            location: self.location(span.start),
            message: message.into(),
            limit: None,
        }
    }

    fn error(&mut self, span: Range<usize>, message: impl Into<String>) {
        let d = self.diag(span, message);
        self.errors.push(d);
    }

    fn quantity(&mut self, value: &Raw, kind: Kind) -> Option<f64> {
        let parsed = match value.get_ref() {
            Value::String(text) => units::parse(text, kind),
            Value::Integer(v) => Err(bare(*v as f64, kind)),
            Value::Float(v) => Err(bare(*v, kind)),
            other => Err(format!(
                "expected {}, written as a string; found {}",
                kind.describe(),
                type_name(other)
            )),
        };
        match parsed {
            // The device holds fields and frequencies as f32, and no range
            // of the script's is checked before they become one: past its
            // largest they would arrive as infinity and be refused as
            // another field's (a constant's as an offset).
            Ok(v)
                if matches!(kind, Kind::Field | Kind::Frequency)
                    && v.abs() > f64::from(f32::MAX) =>
            {
                let text = match value.get_ref() {
                    Value::String(t) => t.trim(),
                    _ => "",
                };
                self.error(value.span(), too_large(text, kind));
                None
            }
            Ok(v) => Some(v),
            Err(e) => {
                self.error(value.span(), e);
                None
            }
        }
    }

    /// A `heading`, held to the range a phase has: an angle past it (say
    /// `1e30 deg`) has lost its meaning in rounding, and would turn the body
    /// frame in a direction nobody wrote.
    fn heading(&mut self, value: &Raw) -> Option<f64> {
        let v = self.quantity(value, Kind::Angle)?;
        if v.abs() <= MAX_PHASE_DEG as f64 {
            return Some(v);
        }
        // Quoted as written: a number this far out prints as hundreds of
        // digits.
        let written = value.get_ref().as_str().unwrap_or_default().trim();
        self.errors.push(
            self.diag(
                value.span(),
                format!("invalid heading: \"{written}\" is not within +-{MAX_PHASE_DEG} deg"),
            )
            .with_limit(Some(format!("MAX_PHASE_DEG = {MAX_PHASE_DEG} deg"))),
        );
        None
    }

    /// The text of a value that must be a string (`key` names it).
    fn string<'v>(&mut self, value: &'v Raw, key: &str, example: &str) -> Option<&'v str> {
        match value.get_ref() {
            Value::String(s) => Some(s),
            other => {
                self.error(
                    value.span(),
                    format!(
                        "`{key}` must be a string, e.g. {key} = {example}; found {}",
                        type_name(other)
                    ),
                );
                None
            }
        }
    }

    /// A `name`, `description` or `label`: a string, made safe to print.
    fn display_text(&mut self, value: &Option<Raw>, key: &str) -> Option<String> {
        let v = value.as_ref()?;
        self.string(v, key, "\"...\"")
            .map(|s| text::printable(s).into_owned())
    }
}

/// The message for a number written without its unit.
fn bare(v: f64, kind: Kind) -> String {
    format!(
        "{v} has no unit; write it as a string, e.g. \"{v} {}\"",
        kind.example_unit()
    )
}

/// `v` to six significant digits: the reciprocal of a limit held in an
/// `f32` (1/0.001 is 999.99994) reads as the round number it stands for.
fn short(v: f32) -> String {
    let rounded: f32 = format!("{v:.5e}").parse().unwrap_or(v);
    rounded.to_string()
}

/// A TOML value's type, for messages.
fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

/// A compiled segment before blocks are expanded.
#[derive(Clone)]
struct Compiled {
    segment: Segment,
    source: SegmentSource,
}

pub fn compile(text: &str, origin: &str) -> Result<Program, GaitError> {
    let line_starts = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let mut ctx = Ctx {
        text,
        origin,
        errors: Vec::new(),
        line_starts,
    };
    // Unknown keys first, all of them: they are problems like any other,
    // and the reading below ignores them rather than stopping at the first.
    match toml::from_str::<Keys>(text) {
        Ok(keys) => {
            for (span, message) in unknown_keys(&keys) {
                ctx.error(span, message);
            }
        }
        Err(e) => return Err(toml_error(ctx, &e)),
    }
    let script: Script = match toml::from_str(text) {
        Ok(s) => s,
        Err(e) => return Err(toml_error(ctx, &e)),
    };

    let mut heading = match &script.heading {
        Some(h) => ctx.heading(h).unwrap_or(0.0),
        None => 0.0,
    };
    let name = ctx.display_text(&script.name, "name");
    let description = ctx.display_text(&script.description, "description");
    let mut out: Vec<Compiled> = Vec::new();
    // Set once the program has more than MAX_SEGMENTS: said once, where it
    // happens; the steps after it are still checked, but not kept.
    let mut overflowed = false;
    if script.step.is_empty() {
        ctx.error(
            0..0,
            "the script has no steps; add at least one [[step]] with a duration",
        );
    }
    for step in &script.step {
        let span = step.span();
        let step = step.get_ref();
        if let Some(h) = &step.heading {
            if let Some(v) = ctx.heading(h) {
                heading = v;
            }
        }
        let repeat = repeat_of(&mut ctx, step, span.clone());
        let kept = out.len();
        match &step.block {
            Some(name) => {
                let Some(name) = ctx
                    .string(name, "block", "\"crawl\"")
                    .map(|n| Spanned::new(name.span(), n.to_owned()))
                else {
                    continue;
                };
                for (key, present) in [
                    ("duration", step.duration.is_some()),
                    ("frame", step.frame.is_some()),
                    ("x", step.x.is_some()),
                    ("y", step.y.is_some()),
                    ("z", step.z.is_some()),
                    ("label", step.label.is_some()),
                ] {
                    if present {
                        ctx.error(
                            span.clone(),
                            format!("a step that plays a block cannot have its own `{key}`; put it in the block's segments"),
                        );
                    }
                }
                let Some(block) = script.blocks.get(name.get_ref()) else {
                    let known: Vec<&str> = script.blocks.keys().map(String::as_str).collect();
                    ctx.error(
                        name.span(),
                        format!(
                            "no block named \"{}\" (blocks defined: {})",
                            name.get_ref(),
                            if known.is_empty() {
                                "none".to_owned()
                            } else {
                                known.join(", ")
                            }
                        ),
                    );
                    continue;
                };
                if block.segment.is_empty() {
                    ctx.error(
                        name.span(),
                        format!(
                            "block \"{}\" has no segments, so this step would play nothing; \
                             give the block at least one [[blocks.{}.segment]] with a duration",
                            text::printable(name.get_ref()),
                            text::printable(name.get_ref()),
                        ),
                    );
                    continue;
                }
                let mut body = Vec::new();
                for seg in &block.segment {
                    let seg_span = seg.span();
                    let seg = seg.get_ref();
                    if seg.block.is_some() || seg.heading.is_some() {
                        ctx.error(
                            seg_span.clone(),
                            "a block's segment cannot play another block or set the heading; do that in the program's steps",
                        );
                        continue;
                    }
                    let seg_repeat = repeat_of(&mut ctx, seg, seg_span.clone());
                    let label = ctx
                        .display_text(&seg.label, "label")
                        .or_else(|| Some(text::printable(name.get_ref()).into_owned()));
                    if let Some(c) =
                        segment(&mut ctx, seg, seg_span, heading, seg_repeat.value, label)
                    {
                        body.push(c);
                    }
                }
                if body.len() == 1 {
                    // A one-segment block repeats on the device: one entry.
                    let mut c = body.pop().expect("one segment");
                    let total = c.segment.repeat as u64 * repeat.value as u64;
                    match u16::try_from(total) {
                        Ok(r) if r <= MAX_REPEAT => {
                            c.segment.repeat = r;
                            out.push(c);
                        }
                        _ => ctx.error(
                            repeat.span,
                            format!("this repeat plays the block's segment {total} times, more than the device accepts"),
                        ),
                    }
                } else if out.len() + body.len() * repeat.value as usize > MAX_SEGMENTS {
                    // Not expanded: the count is known without it.
                    if !overflowed {
                        overflowed = true;
                        let total = out.len() + body.len() * repeat.value as usize;
                        ctx.errors.push(too_many(&ctx, repeat.span.clone(), total));
                    }
                } else {
                    for _ in 0..repeat.value {
                        out.extend(body.iter().cloned());
                    }
                }
            }
            None => {
                let label = ctx.display_text(&step.label, "label");
                if let Some(c) = segment(&mut ctx, step, span.clone(), heading, repeat.value, label)
                {
                    out.push(c);
                }
            }
        }
        if out.len() > MAX_SEGMENTS {
            if !overflowed {
                overflowed = true;
                ctx.errors.push(too_many(&ctx, span, out.len()));
            }
            // Keep the count bounded by the limit whatever follows.
            out.truncate(kept);
        }
    }

    if !ctx.errors.is_empty() {
        ctx.errors
            .sort_by_key(|d| (d.location.line, d.location.column));
        return Err(GaitError {
            diagnostics: ctx.errors,
        });
    }
    Ok(Program {
        name: name.unwrap_or_else(|| text::printable(origin).into_owned()),
        description: description.unwrap_or_default(),
        segments: out.iter().map(|c| c.segment).collect(),
        sources: out.into_iter().map(|c| c.source).collect(),
    })
}

/// The problems found so far and `e`, an error of the TOML reading that
/// ends it, in the order of the text.
fn toml_error(mut ctx: Ctx, e: &toml::de::Error) -> GaitError {
    let span = e.span().unwrap_or(0..0);
    ctx.error(span, e.message().trim().to_owned());
    ctx.errors
        .sort_by_key(|d| (d.location.line, d.location.column));
    GaitError {
        diagnostics: ctx.errors,
    }
}

/// The one error of a program with more than [`MAX_SEGMENTS`] segments, at
/// the step where it gets there.
fn too_many(ctx: &Ctx, span: Range<usize>, total: usize) -> Diagnostic {
    ctx.diag(span,
        format!(
            "the program reaches {total} segments at this step, more than the {MAX_SEGMENTS} a script \
             may have; use fewer steps, or repeat one-segment blocks (each plays as one segment)"
        ),
    )
    .with_limit(Some(format!("MAX_SEGMENTS = {MAX_SEGMENTS}")))
}

struct Repeat {
    value: u16,
    span: Range<usize>,
}

/// The `repeat` of a step or segment, checked against the protocol's range.
fn repeat_of(ctx: &mut Ctx, step: &Step, span: Range<usize>) -> Repeat {
    match &step.repeat {
        None => Repeat { value: 1, span },
        Some(r) => {
            let v = match r.get_ref() {
                Value::Integer(v) => *v,
                other => {
                    let found = match other {
                        Value::Float(f) => format!("{f}, not a whole number"),
                        other => type_name(other).to_owned(),
                    };
                    ctx.errors.push(
                        ctx.diag(r.span(),
                            format!(
                                "repeat must be a plain whole number between 1 and {MAX_REPEAT} (e.g. repeat = 3); found {found}"
                            ),
                        )
                        .with_limit(Some(format!("MAX_REPEAT = {MAX_REPEAT}"))),
                    );
                    return Repeat {
                        value: 1,
                        span: r.span(),
                    };
                }
            };
            if v < 1 || v > MAX_REPEAT as i64 {
                ctx.errors.push(
                    ctx.diag(
                        r.span(),
                        format!("repeat {v} is out of range: must be between 1 and {MAX_REPEAT}"),
                    )
                    .with_limit(Some(format!("MAX_REPEAT = {MAX_REPEAT}"))),
                );
                Repeat {
                    value: 1,
                    span: r.span(),
                }
            } else {
                Repeat {
                    value: v as u16,
                    span: r.span(),
                }
            }
        }
    }
}

/// Compiles one segment: units, frame rotation, then the protocol's check.
fn segment(
    ctx: &mut Ctx,
    step: &Step,
    span: Range<usize>,
    heading: f64,
    repeat: u16,
    label: Option<String>,
) -> Option<Compiled> {
    let errors_before = ctx.errors.len();
    let Some(duration) = &step.duration else {
        ctx.error(
            span,
            "this segment has no `duration`; add e.g. duration = \"0.5 s\"",
        );
        return None;
    };
    // A wrong duration must not hide the axes' problems: they are checked
    // with a stand-in (a ramp's `over` defaults to it), then nothing is kept.
    let duration_s = match ctx.quantity(duration, Kind::Time) {
        Some(d) if (1.0..=u32::MAX as f64).contains(&(d * 1e6).round()) => d,
        Some(_) => {
            let r = NackReason::InvalidValue {
                field: Field::Duration,
                axis: None,
            };
            ctx.errors.push(
                ctx.diag(duration.span(), explain::nack(&r))
                    .with_limit(explain::limit_name(&r)),
            );
            1.0
        }
        None => 1.0,
    };
    let duration_us = (duration_s * 1e6).round();
    let body = match &step.frame {
        None => false,
        Some(f) => match ctx.string(f, "frame", "\"body\"") {
            Some("global") | None => false,
            Some("body") => true,
            Some(other) => {
                ctx.error(
                    f.span(),
                    format!("unknown frame \"{other}\"; write \"global\" or \"body\""),
                );
                false
            }
        },
    };
    let specs = [&step.x, &step.y, &step.z];
    let mut axes = [Waveform::ZERO; 3];
    let mut spans: [Range<usize>; 3] = [span.clone(), span.clone(), span.clone()];
    let mut read = [false; 3];
    for i in 0..3 {
        if let Some(spec) = specs[i] {
            spans[i] = spec.span();
            if let Some(w) = waveform(ctx, spec, duration_s) {
                axes[i] = w;
                read[i] = true;
            }
        }
    }
    // Of a step that already has a problem, the axes that were read are
    // still checked on their own below (a square's duty, a field over its
    // axis's limit), so that one problem does not hide another; in the body
    // frame an axis's global waveform needs the others, so nothing more is
    // said.
    let failed = ctx.errors.len() > errors_before;
    if failed && body {
        return None;
    }
    if body {
        match frame::to_global(heading, &axes[0], &axes[1]) {
            Ok((x, y)) => {
                let body_spans = [spans[0].clone(), spans[1].clone()];
                for (g, global_span) in spans.iter_mut().take(2).enumerate() {
                    if let Some(b) =
                        (0..2).find(|&b| specs[b].is_some() && frame::contributes(heading, b, g))
                    {
                        *global_span = body_spans[b].clone();
                    }
                }
                axes[0] = x;
                axes[1] = y;
            }
            Err(g) => {
                ctx.error(
                    span,
                    format!(
                        "at heading {heading} deg the body X and Y waveforms both land on global {} \
                         with different shapes or timing, which one axis cannot play; \
                         use a heading that is a multiple of 90 deg, or drive one in-plane body axis",
                        Axis::ALL[g]
                    ),
                );
                return None;
            }
        }
    }
    let segment = Segment {
        duration_us: duration_us as u32,
        repeat,
        axes,
    };
    // Each axis on its own first, so that every axis over its limit is
    // reported, not only the first.
    let checked = if failed { read } else { [true; 3] };
    let per_axis = Axis::ALL
        .iter()
        .filter(|a| checked[a.index()])
        .filter_map(|&a| {
            let w = &axes[a.index()];
            w.check(a).err().map(|r| explain::signed(r, w))
        });
    let mut reasons: Vec<NackReason> = per_axis.collect();
    if reasons.is_empty() && !failed {
        reasons.extend(segment.check().err());
    }
    for reason in &reasons {
        let reason = *reason;
        let at = match reason {
            NackReason::LimitExceeded { axis, .. }
            | NackReason::SlewExceeded { axis, .. }
            | NackReason::InvalidValue {
                axis: Some(axis), ..
            } => spans[axis.index()].clone(),
            NackReason::InvalidValue {
                field: Field::Duration,
                ..
            } => duration.span(),
            NackReason::InvalidValue {
                field: Field::Repeat,
                ..
            } => step.repeat.as_ref().map_or(span.clone(), |r| r.span()),
            _ => span.clone(),
        };
        let mut message = explain::nack(&reason);
        if body {
            message.push_str(&format!(" (after turning the body frame by {heading} deg)"));
        }
        ctx.errors.push(
            ctx.diag(at, message)
                .with_limit(explain::limit_name(&reason)),
        );
    }
    if failed || !reasons.is_empty() {
        return None;
    }
    Some(Compiled {
        segment,
        source: SegmentSource {
            label,
            location: ctx.location(span.start),
            heading_deg: heading,
        },
    })
}

/// Why `text`, a value of `kind`, cannot be sent: past the largest f32.
fn too_large(text: &str, kind: Kind) -> String {
    format!(
        "\"{}\" is too large: the device's numbers end at about 3.4e38 {}",
        text::printable(text),
        kind.example_unit()
    )
}

/// One axis's waveform from its text.
fn waveform(ctx: &mut Ctx, spec: &Spanned<AxisSpec>, duration_s: f64) -> Option<Waveform> {
    let span = spec.span();
    match spec.get_ref() {
        AxisSpec::Constant(text) => match units::parse(text, Kind::Field) {
            Ok(v) if v.abs() > f64::from(f32::MAX) => {
                ctx.error(span, too_large(text.trim(), Kind::Field));
                None
            }
            Ok(v) => Some(Waveform::constant(v as f32)),
            Err(e) => {
                ctx.error(span, e);
                None
            }
        },
        AxisSpec::Table(t) => table(ctx, t, span, duration_s),
        AxisSpec::Invalid(message) => {
            ctx.error(span, message.clone());
            None
        }
    }
}

fn table(ctx: &mut Ctx, t: &AxisTable, span: Range<usize>, duration_s: f64) -> Option<Waveform> {
    let kinds = [
        ("constant", t.constant.is_some()),
        ("square", t.square.is_some()),
        ("sine", t.sine.is_some()),
        ("from/to", t.from.is_some() || t.to.is_some()),
    ];
    let given: Vec<&str> = kinds.iter().filter(|k| k.1).map(|k| k.0).collect();
    if given.len() != 1 {
        ctx.error(
            span,
            format!(
                "a waveform table needs exactly one of `constant`, `square`, `sine` or `from`/`to`; found {}",
                if given.is_empty() { "none".to_owned() } else { given.join(", ") }
            ),
        );
        return None;
    }
    let not_for = |ctx: &mut Ctx, what: &str, keys: &[(&str, Option<Range<usize>>)]| {
        for (key, s) in keys {
            if let Some(s) = s {
                ctx.error(s.clone(), format!("`{key}` does not apply to a {what}"));
            }
        }
    };
    let sp = |v: &Option<Raw>| v.as_ref().map(|v| v.span());
    let errors_before = ctx.errors.len();
    let w = match given[0] {
        "constant" => {
            not_for(
                ctx,
                "constant",
                &[
                    ("frequency", sp(&t.frequency)),
                    ("phase", sp(&t.phase)),
                    ("offset", sp(&t.offset)),
                    ("over", sp(&t.over)),
                    ("duty", t.duty.as_ref().map(|d| d.span())),
                ],
            );
            let v = ctx.quantity(t.constant.as_ref()?, Kind::Field)?;
            Waveform::constant(v as f32)
        }
        "from/to" => {
            not_for(
                ctx,
                "ramp",
                &[
                    ("frequency", sp(&t.frequency)),
                    ("phase", sp(&t.phase)),
                    ("offset", sp(&t.offset)),
                    ("duty", t.duty.as_ref().map(|d| d.span())),
                ],
            );
            let (Some(from), Some(to)) = (&t.from, &t.to) else {
                ctx.error(span, "a ramp needs both `from` and `to`");
                return None;
            };
            let from = ctx.quantity(from, Kind::Field);
            let to = ctx.quantity(to, Kind::Field);
            let over = match &t.over {
                Some(o) => ctx.quantity(o, Kind::Time),
                None => Some(duration_s),
            };
            let w = Waveform::ramp(from? as f32, to? as f32, over? as f32);
            // The protocol holds a ramp to the frequency range of a wave
            // (its frequency is 1/over) and would report the axis and a
            // frequency; what the script wrote, and must change, is a length.
            if !(MIN_FREQUENCY_HZ..=MAX_FREQUENCY_HZ).contains(&w.frequency_hz) {
                let range = format!(
                    "a ramp lasts between {} s and {} s (its frequency, 1/over, is held to {MIN_FREQUENCY_HZ}..={MAX_FREQUENCY_HZ} Hz)",
                    short(1.0 / MAX_FREQUENCY_HZ),
                    short(1.0 / MIN_FREQUENCY_HZ)
                );
                let (at, message) = match &t.over {
                    Some(o) => (o.span(), format!("invalid ramp length `over`: {range}")),
                    None => (
                        span,
                        format!(
                            "this ramp lasts its segment's duration, {duration_s} s, as it has no `over`: \
                             {range}; give it an `over`"
                        ),
                    ),
                };
                let limit = explain::limit_name(&NackReason::InvalidValue {
                    field: Field::Frequency,
                    axis: None,
                });
                ctx.errors.push(ctx.diag(at, message).with_limit(limit));
                return None;
            }
            w
        }
        periodic => {
            let (amplitude, shape) = if periodic == "square" {
                let duty = match t.duty.as_ref().map(|d| (d, d.get_ref())) {
                    None => 0.5,
                    Some((_, Value::Float(f))) => *f,
                    Some((_, Value::Integer(i))) => *i as f64,
                    Some((d, other)) => {
                        ctx.error(
                            d.span(),
                            format!(
                                "`duty` is a plain fraction of the period, e.g. duty = 0.25; found {}",
                                type_name(other)
                            ),
                        );
                        0.5
                    }
                };
                (t.square.as_ref()?, Shape::Square { duty: duty as f32 })
            } else {
                not_for(ctx, "sine", &[("duty", t.duty.as_ref().map(|d| d.span()))]);
                (t.sine.as_ref()?, Shape::Sine)
            };
            not_for(ctx, periodic, &[("over", sp(&t.over))]);
            let amplitude = ctx.quantity(amplitude, Kind::Field);
            let frequency = match &t.frequency {
                Some(f) => ctx.quantity(f, Kind::Frequency),
                None => {
                    ctx.error(
                        span.clone(),
                        format!("a {periodic} wave needs a `frequency`, e.g. frequency = \"2 Hz\""),
                    );
                    None
                }
            };
            let phase = match &t.phase {
                Some(p) => ctx.quantity(p, Kind::Angle),
                None => Some(0.0),
            };
            let offset = match &t.offset {
                Some(o) => ctx.quantity(o, Kind::Field),
                None => Some(0.0),
            };
            Waveform {
                shape,
                amplitude_mt: amplitude? as f32,
                offset_mt: offset? as f32,
                frequency_hz: frequency? as f32,
                phase_deg: phase? as f32,
            }
        }
    };
    (ctx.errors.len() == errors_before).then_some(w)
}
