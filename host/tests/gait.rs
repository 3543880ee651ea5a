//! Gait scripts: parsing, units, blocks, frames, and errors that point at
//! the offending text and name the limit.

use helmsman_host::gait::{parse_str, GaitError};
use helmsman_protocol::{Shape, Waveform};

fn errors(text: &str) -> GaitError {
    parse_str(text, "t.toml").expect_err("the script should be refused")
}

/// Line and column of each of the errors' diagnostics, in order.
fn positions(e: &GaitError) -> Vec<(usize, usize)> {
    e.diagnostics
        .iter()
        .map(|d| (d.location.line, d.location.column))
        .collect()
}

#[test]
fn segments_blocks_and_repeats_expand_in_order() {
    let text = r#"
name = "demo"
[blocks.crawl]
[[blocks.crawl.segment]]
duration = "0.5 s"
y = { square = "10 mT", frequency = "2 Hz" }
z = { square = "10 mT", frequency = "2 Hz", phase = "180 deg" }

[blocks.pair]
[[blocks.pair.segment]]
duration = "100 ms"
x = "1 mT"
[[blocks.pair.segment]]
duration = "100 ms"
x = "-1 mT"

[[step]]
block = "crawl"
repeat = 4
[[step]]
block = "pair"
repeat = 2
[[step]]
label = "switch"
duration = "0.75 s"
y = { from = "0 mT", to = "24 mT" }
"#;
    let p = parse_str(text, "t.toml").unwrap();
    assert_eq!(p.name, "demo");
    // The one-segment block repeats on the device; the two-segment block is unrolled.
    assert_eq!(p.segments.len(), 1 + 4 + 1);
    assert_eq!(p.segments[0].repeat, 4);
    assert_eq!(p.segments[0].axes[2], Waveform::square(10.0, 2.0, 180.0));
    assert_eq!(p.segments[1].axes[0].offset_mt, 1.0);
    assert_eq!(p.segments[2].axes[0].offset_mt, -1.0);
    assert_eq!(p.segments[3].axes[0].offset_mt, 1.0);
    assert_eq!(p.segments[5].axes[1], Waveform::ramp(0.0, 24.0, 0.75));
    assert_eq!(p.sources[0].label.as_deref(), Some("crawl"));
    assert_eq!(p.sources[5].label.as_deref(), Some("switch"));
    assert!((p.duration_s() - (2.0 + 0.4 + 0.75)).abs() < 1e-9);
    assert_eq!(p.peak_mt(), [1.0, 24.0, 10.0]);
    assert_eq!(p.segment_at(2.1), Some(2));
    assert_eq!(p.segment_at(10.0), None);
}

#[test]
fn body_frame_fields_follow_the_stated_heading() {
    let text = r#"
heading = "0 deg"
[[step]]
duration = "1 s"
frame = "body"
y = "24 mT"
[[step]]
heading = "-90 deg"
duration = "1 s"
frame = "body"
y = { square = "10 mT", frequency = "2 Hz" }
z = "5 mT"
"#;
    let p = parse_str(text, "t.toml").unwrap();
    assert_eq!(
        p.segments[0].axes,
        [Waveform::ZERO, Waveform::constant(24.0), Waveform::ZERO]
    );
    // Heading -90 deg: body Y lies along global +x.
    assert_eq!(p.segments[1].axes[0], Waveform::square(10.0, 2.0, 0.0));
    assert_eq!(p.segments[1].axes[1], Waveform::ZERO);
    assert_eq!(p.segments[1].axes[2], Waveform::constant(5.0));
    assert_eq!(p.sources[1].heading_deg, -90.0);
}

#[test]
fn limit_violations_point_at_the_value_and_name_the_limit() {
    let e = errors("[[step]]\nduration = \"1 s\"\nx = \"30.1 mT\"\n");
    let d = &e.diagnostics[0];
    assert_eq!((d.location.line, d.location.column), (3, 5));
    assert_eq!(d.limit.as_deref(), Some("FIELD_LIMIT_MT[x] = 30 mT"));
    assert!(
        e.to_string()
            .starts_with("t.toml:3:5: field limit exceeded on x"),
        "{e}"
    );

    // A sine's peak is amplitude plus offset.
    let e = errors("[[step]]\nduration = \"1 s\"\nz = { sine = \"10 mT\", offset = \"5.5 mT\", frequency = \"1 Hz\" }\n");
    assert_eq!(
        e.diagnostics[0].limit.as_deref(),
        Some("FIELD_LIMIT_MT[z] = 15 mT")
    );

    // In the body frame the error points at the body axis that lands on the global one.
    let e = errors(
        "heading = \"90 deg\"\n[[step]]\nduration = \"1 s\"\nframe = \"body\"\nx = \"25.5 mT\"\n",
    );
    let d = &e.diagnostics[0];
    assert_eq!(d.location.line, 5);
    assert_eq!(d.limit.as_deref(), Some("FIELD_LIMIT_MT[y] = 25 mT"));

    let e =
        errors("[[step]]\nduration = \"1 s\"\nx = { square = \"1 mT\", frequency = \"2 kHz\" }\n");
    assert!(e.diagnostics[0]
        .limit
        .as_deref()
        .unwrap()
        .contains("MAX_FREQUENCY_HZ"));
}

#[test]
fn a_heading_is_held_to_the_range_of_a_phase() {
    let text =
        "heading = \"1e30 deg\"\n[[step]]\nduration = \"1 s\"\nframe = \"body\"\nx = \"20 mT\"\n\
                [[step]]\nheading = \"-1e300 deg\"\nduration = \"1 s\"\n";
    let e = errors(text);
    let at = positions(&e);
    assert_eq!(at, [(1, 11), (7, 11)], "{e}");
    assert_eq!(
        e.diagnostics[0].message,
        "invalid heading: \"1e30 deg\" is not within +-360 deg"
    );
    assert_eq!(
        e.diagnostics[1].limit.as_deref(),
        Some("MAX_PHASE_DEG = 360 deg")
    );
    // The limits themselves are headings.
    let p = parse_str(
        "heading = \"-360 deg\"\n[[step]]\nheading = \"360 deg\"\nduration = \"1 s\"\n",
        "t.toml",
    )
    .unwrap();
    assert_eq!(p.sources[0].heading_deg, 360.0);
}

#[test]
fn a_ramp_too_short_or_too_long_points_at_its_length() {
    for over in ["0 s", "-1 s", "2000 s", "0.5 ms"] {
        let text = format!(
            "[[step]]\nduration = \"1 s\"\ny = {{ from = \"0 mT\", to = \"3 mT\", over = \"{over}\" }}\n"
        );
        let e = errors(&text);
        let d = &e.diagnostics[0];
        assert_eq!(e.diagnostics.len(), 1, "{e}");
        assert_eq!((d.location.line, d.location.column), (3, 42), "{e}");
        assert_eq!(
            d.message,
            "invalid ramp length `over`: a ramp lasts between 0.001 s and 1000 s \
             (its frequency, 1/over, is held to 0.001..=1000 Hz)"
        );
        assert!(d.limit.as_deref().unwrap().contains("MIN_FREQUENCY_HZ"));
    }
    // Without `over`, a ramp lasts its segment, which may be longer.
    let e = errors("[[step]]\nduration = \"2000 s\"\ny = { from = \"0 mT\", to = \"3 mT\" }\n");
    assert_eq!(e.diagnostics[0].location.line, 3, "{e}");
    assert!(
        e.diagnostics[0]
            .message
            .contains("segment's duration, 2000 s"),
        "{e}"
    );
    // The ends of the range are ramps.
    for over in ["1 ms", "1000 s"] {
        let text = format!(
            "[[step]]\nduration = \"1 s\"\ny = {{ from = \"0 mT\", to = \"3 mT\", over = \"{over}\" }}\n"
        );
        parse_str(&text, "t.toml").unwrap();
    }
}

#[test]
fn limits_themselves_are_accepted() {
    let p = parse_str(
        "[[step]]\nduration = \"1 s\"\nx = \"30 mT\"\ny = \"-25 mT\"\nz = \"15 mT\"\n",
        "t.toml",
    )
    .unwrap();
    assert_eq!(p.peak_mt(), [30.0, 25.0, 15.0]);
}

#[test]
fn every_problem_is_reported_with_its_position() {
    let text = "[[step]]\nduration = \"1\"\n[[step]]\nduration = \"1 s\"\ny = \"2 Hz\"\n[[step]]\nblock = \"nope\"\n";
    let e = errors(text);
    let lines: Vec<usize> = e.diagnostics.iter().map(|d| d.location.line).collect();
    assert_eq!(lines, vec![2, 5, 7], "{e}");
    assert!(e.diagnostics[0].message.contains("no unit"));
    assert!(e.diagnostics[1].message.contains("unknown unit \"Hz\""));
    assert!(e.diagnostics[2].message.contains("no block named \"nope\""));
}

#[test]
fn toml_errors_and_unknown_keys_have_positions() {
    let e = errors("[[step]]\nduration = \"1 s\"\nxx = \"1 mT\"\n");
    assert_eq!(e.diagnostics[0].location.line, 3, "{e}");
    let e = errors("[[step]]\nduration = \"1 s\"\nx = 24\n");
    assert_eq!(e.diagnostics[0].location.line, 3, "{e}");
    assert!(e.to_string().contains("no unit"), "{e}");
    let e = errors("[[step]\n");
    assert_eq!(e.diagnostics[0].location.line, 1);
}

#[test]
fn unknown_keys_are_reported_with_every_other_problem() {
    let text =
        "[[step]]\nduration = \"1 s\"\ny = \"40 mT\"\n[[step]]\nduration = \"1 s\"\nbogus = 1\n\
                [[step]]\nduration = \"1 s\"\nz = \"40 mT\"\n";
    let e = errors(text);
    let at = positions(&e);
    assert_eq!(at, [(3, 5), (6, 1), (9, 5)], "{e}");
    assert_eq!(
        e.diagnostics[1].message,
        "unknown field `bogus`, expected one of `block`, `heading`, `repeat`, `label`, \
         `duration`, `frame`, `x`, `y`, `z`"
    );
    assert!(e.diagnostics[2].message.contains("on z"), "{e}");

    // A misspelt key does not hide a later problem, nor a later misspelling,
    // in a waveform table, a block or at the top.
    let text = "nmae = \"x\"\n[blocks.b]\ncolour = 1\n[[blocks.b.segment]]\nduration = \"1 s\"\n\
                y = { sine = \"5 mT\", frequency = \"1 Hz\", phse = \"3 deg\" }\n\
                [[step]]\nblock = \"b\"\n[[step]]\nduration = \"1 s\"\n\
                y = { from = \"0 mT\", to = \"3 mT\", phase = \"3 deg\" }\n";
    let e = errors(text);
    let found: Vec<(usize, usize, &str)> = e
        .diagnostics
        .iter()
        .map(|d| {
            let m = d.message.split(',').next().unwrap();
            (d.location.line, d.location.column, m)
        })
        .collect();
    assert_eq!(
        found,
        [
            (1, 1, "unknown field `nmae`"),
            (3, 1, "unknown field `colour`"),
            (6, 42, "unknown field `phse`"),
            (11, 43, "`phase` does not apply to a ramp"),
        ],
        "{e}"
    );
    assert!(
        e.diagnostics[1].message.ends_with("expected `segment`"),
        "{e}"
    );
}

#[test]
fn ramp_and_waveform_tables_are_checked() {
    let p = parse_str(
        "[[step]]\nduration = \"2 s\"\ny = { from = \"0 mT\", to = \"-24 mT\", over = \"0.5 s\" }\nx = { square = \"5 mT\", frequency = \"1 Hz\", duty = 0.25 }\n",
        "t.toml",
    )
    .unwrap();
    let w = p.segments[0].axes[1];
    assert_eq!(w.shape, Shape::Ramp);
    assert_eq!(
        (w.offset_mt, w.amplitude_mt, w.frequency_hz),
        (0.0, -24.0, 2.0)
    );
    assert_eq!(p.segments[0].axes[0].shape, Shape::Square { duty: 0.25 });

    let e = errors("[[step]]\nduration = \"1 s\"\nx = { square = \"5 mT\" }\n");
    assert!(e.to_string().contains("needs a `frequency`"), "{e}");
    let e = errors("[[step]]\nduration = \"1 s\"\nx = { from = \"0 mT\", to = \"1 mT\", phase = \"90 deg\" }\n");
    assert!(
        e.to_string().contains("`phase` does not apply to a ramp"),
        "{e}"
    );
    let e = errors("[[step]]\nduration = \"1 s\"\nx = { sine = \"1 mT\", square = \"1 mT\", frequency = \"1 Hz\" }\n");
    assert!(e.to_string().contains("exactly one"), "{e}");
    let e = errors("[[step]]\nx = \"1 mT\"\n");
    assert!(e.to_string().contains("no `duration`"), "{e}");
    let e = errors("[[step]]\nduration = \"1 s\"\nrepeat = 0\n");
    assert!(
        e.diagnostics[0]
            .limit
            .as_deref()
            .unwrap()
            .starts_with("MAX_REPEAT"),
        "{e}"
    );
}

#[test]
fn every_axis_over_its_limit_is_reported() {
    let e =
        errors("[[step]]\nduration = \"1 s\"\nx = \"30.1 mT\"\ny = \"25.1 mT\"\nz = \"15.1 mT\"\n");
    let limits: Vec<&str> = e
        .diagnostics
        .iter()
        .map(|d| d.limit.as_deref().unwrap())
        .collect();
    assert_eq!(
        limits,
        [
            "FIELD_LIMIT_MT[x] = 30 mT",
            "FIELD_LIMIT_MT[y] = 25 mT",
            "FIELD_LIMIT_MT[z] = 15 mT"
        ]
    );
}

#[test]
fn a_block_with_no_segments_is_an_error_at_the_step_that_plays_it() {
    let text = "[blocks.wiggle]\nsegment = []\n\n[[step]]\nduration = \"1 s\"\ny = \"2 mT\"\n\n[[step]]\nblock = \"wiggle\"\nrepeat = 100\n";
    let e = errors(text);
    assert_eq!(positions(&e), vec![(9, 9)], "{e}");
    assert!(
        e.diagnostics[0]
            .message
            .contains("block \"wiggle\" has no segments, so this step would play nothing"),
        "{e}"
    );
    // Alone, it is the same error rather than a device's refusal.
    let e = errors("[blocks.wiggle]\nsegment = []\n[[step]]\nblock = \"wiggle\"\n");
    assert_eq!(e.diagnostics.len(), 1, "{e}");
    assert!(e.diagnostics[0].message.contains("has no segments"), "{e}");
}

#[test]
fn a_value_past_the_devices_numbers_is_too_large_where_it_is_written() {
    let e = errors("[[step]]\nduration = \"1 s\"\ny = \"1e39 mT\"\n");
    assert_eq!(positions(&e), vec![(3, 5)], "{e}");
    let m = &e.diagnostics[0].message;
    assert!(
        m.contains("\"1e39 mT\" is too large") && !m.contains("offset"),
        "{m}"
    );
    // The largest the device holds is still read (and refused by the limit).
    let e = errors("[[step]]\nduration = \"1 s\"\ny = \"3e38 mT\"\n");
    assert!(!e.diagnostics[0].message.contains("too large:"), "{e}");
}

#[test]
fn a_problem_in_one_part_of_a_step_does_not_hide_the_others() {
    // A duration out of range beside a value that cannot be read; a duty
    // out of range beside a key that does not apply.
    let text = "[[step]]\nduration = \"-1 s\"\nx = \"nan mT\"\n\n[[step]]\nduration = \"1 s\"\nx = { sine = \"5 mT\", frequency = \"2 Hz\", duty = 0.3 }\ny = { square = \"5 mT\", frequency = \"2 Hz\", duty = 1 }\n";
    let e = errors(text);
    let lines: Vec<usize> = e.diagnostics.iter().map(|d| d.location.line).collect();
    assert_eq!(lines, vec![2, 3, 7, 8], "{e}");
    assert!(e.diagnostics[0].message.contains("invalid duration"), "{e}");
    assert!(
        e.diagnostics[3].message.contains("invalid duty cycle on y"),
        "{e}"
    );
}
