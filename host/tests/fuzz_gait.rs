//! Fuzzing the gait-script parser with proptest (the cargo-fuzz target
//! `fuzz/fuzz_targets/gait_script.rs` does the same, longer): arbitrary
//! text, and the example scripts cut short, with bytes replaced, lines
//! dropped or repeated. The parser never panics; what it accepts passes the
//! protocol's own segment check; what it refuses carries a line and column
//! inside the text.
//!
//! `PROPTEST_CASES=100000 cargo test -p helmsman-host --test fuzz_gait` runs
//! longer.

use helmsman_host::gait;
use proptest::prelude::*;

const EXAMPLES: [&str; 4] = [
    include_str!("../../examples/crawl.toml"),
    include_str!("../../examples/swim.toml"),
    include_str!("../../examples/l-path.toml"),
    include_str!("../../examples/switching.toml"),
];

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(cases),
        ..ProptestConfig::default()
    }
}

/// Parses `text` and checks the outcome.
fn check(text: &str) -> Result<(), TestCaseError> {
    match gait::parse_str(text, "fuzz.toml") {
        Ok(program) => {
            for s in &program.segments {
                prop_assert!(
                    s.check().is_ok(),
                    "accepted a segment the device refuses: {s:?}"
                );
            }
            prop_assert!(program.duration_s().is_finite());
        }
        Err(e) => {
            // A line past the last one is allowed: the end of the text.
            let lines = text.split('\n').count();
            prop_assert!(!e.diagnostics.is_empty());
            for d in &e.diagnostics {
                prop_assert_eq!(&d.origin, "fuzz.toml");
                prop_assert!(
                    d.location.line >= 1 && d.location.line <= lines && d.location.column >= 1,
                    "{} outside the text of {} lines",
                    d,
                    lines
                );
                prop_assert!(d.to_string().contains("fuzz.toml"));
            }
        }
    }
    Ok(())
}

/// One edit of an example script.
#[derive(Debug, Clone)]
enum Edit {
    Truncate(prop::sample::Index),
    Replace(prop::sample::Index, char),
    DropLine(prop::sample::Index),
    RepeatLine(prop::sample::Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    let ch = prop_oneof![
        Just('"'),
        Just('='),
        Just('['),
        Just(']'),
        Just('\n'),
        Just('-'),
        Just('9'),
        Just('e'),
        any::<char>()
    ];
    prop_oneof![
        any::<prop::sample::Index>().prop_map(Edit::Truncate),
        (any::<prop::sample::Index>(), ch).prop_map(|(i, c)| Edit::Replace(i, c)),
        any::<prop::sample::Index>().prop_map(Edit::DropLine),
        any::<prop::sample::Index>().prop_map(Edit::RepeatLine),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let chars: Vec<char> = text.chars().collect();
    let lines: Vec<&str> = text.lines().collect();
    match e {
        Edit::Truncate(i) => chars[..i.index(chars.len() + 1)].iter().collect(),
        Edit::Replace(i, c) => {
            let mut v = chars.clone();
            if !v.is_empty() {
                let k = i.index(v.len());
                v[k] = *c;
            }
            v.into_iter().collect()
        }
        Edit::DropLine(i) if !lines.is_empty() => {
            let k = i.index(lines.len());
            let mut v = lines.clone();
            v.remove(k);
            v.join("\n")
        }
        Edit::RepeatLine(i) if !lines.is_empty() => {
            let k = i.index(lines.len());
            let mut v = lines.clone();
            v.insert(k, lines[k]);
            v.join("\n")
        }
        _ => text.to_owned(),
    }
}

proptest! {
    #![proptest_config(config(5_000))]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        check(&text)?;
    }

    #[test]
    fn damaged_examples_never_panic(
        which in 0usize..EXAMPLES.len(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let mut text = EXAMPLES[which].to_owned();
        for e in &edits {
            text = apply(&text, e);
        }
        check(&text)?;
    }
}

#[test]
fn every_example_parses_as_shipped() {
    for text in EXAMPLES {
        gait::parse_str(text, "example.toml").expect("a shipped example parses");
    }
}
