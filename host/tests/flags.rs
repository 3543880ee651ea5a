//! The flag parsers of the `helmsman` command under arbitrary input: none
//! panics, what one accepts is within its documented range, and values
//! written in the usual ways read back as written.

use std::time::Duration;

use helmsman_host::flags::{self, MAX_HOLD, MAX_PREVIEW_TICK_HZ, MAX_TIMEOUT_MS};
use helmsman_protocol::limits::MAX_TELEMETRY_HZ;
use proptest::prelude::*;

/// Text that looks like what a user types into a flag, and text that
/// does not: numbers, exponents, units, signs, junk and control characters.
fn typed() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:e}")),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        Just("NaN".to_owned()),
        Just("-inf".to_owned()),
        Just("1e400".to_owned()),
    ];
    let unit = prop_oneof![
        Just(""),
        Just(" s"),
        Just("s"),
        Just(" ms"),
        Just(" us"),
        Just(" min"),
        Just(" mT"),
        Just(" T"),
        Just(" uT"),
        Just(" Hz"),
        Just(" kHz"),
        Just(" deg"),
        Just(" parsec"),
    ];
    prop_oneof![
        (number, unit).prop_map(|(n, u)| format!("{n}{u}")),
        "\\PC{0,24}",
        "[-+0-9.eE \\x00-\\x1f]{0,16}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn no_parser_panics_and_what_each_accepts_is_in_range(text in typed()) {
        if let Ok(v) = flags::field_mt(&text) {
            prop_assert!(v.is_finite());
        }
        if let Ok(d) = flags::hold(&text) {
            prop_assert!(d > Duration::ZERO && d <= MAX_HOLD, "{text:?} -> {d:?}");
        }
        if let Ok(t) = flags::tick_hz(&text) {
            prop_assert!((1..=MAX_PREVIEW_TICK_HZ).contains(&t));
        }
        if let Ok(t) = flags::telemetry_hz(&text) {
            prop_assert!((1..=MAX_TELEMETRY_HZ).contains(&t));
        }
        if let Ok(t) = flags::timeout_ms(&text) {
            prop_assert!((1..=MAX_TIMEOUT_MS).contains(&t));
        }
        if let Ok(b) = flags::baud(&text) {
            prop_assert!(b >= 1);
        }
        if let Ok(r) = flags::rate_hz(&text) {
            prop_assert!(r.is_finite() && r > 0.0);
        }
        // Refusals are one line, with no control character of the input.
        for e in [
            flags::field_mt(&text).err(),
            flags::hold(&text).err(),
            flags::tick_hz(&text).err(),
            flags::rate_hz(&text).err(),
        ]
        .into_iter()
        .flatten()
        {
            prop_assert!(!e.chars().any(char::is_control), "{e:?}");
        }
    }

    #[test]
    fn fields_read_back_as_written_with_or_without_their_unit(v in -1e6f32..1e6f32) {
        prop_assert_eq!(flags::field_mt(&v.to_string()), Ok(v));
        let with_unit = flags::field_mt(&format!("{v} mT")).unwrap();
        prop_assert!((with_unit - v).abs() <= v.abs() * 1e-6);
        let tesla = flags::field_mt(&format!("{} T", v as f64 / 1000.0)).unwrap();
        prop_assert!((tesla - v).abs() <= v.abs() * 1e-5 + 1e-6);
    }

    #[test]
    fn holds_are_accepted_exactly_from_a_nanosecond_to_a_day(s in -1e7f64..1e7f64) {
        let got = flags::hold(&format!("{s} s"));
        let expected = s >= 1e-9 && s <= MAX_HOLD.as_secs_f64();
        prop_assert_eq!(got.is_ok(), expected, "{} s: {:?}", s, got);
        if let Ok(d) = got {
            prop_assert!((d.as_secs_f64() - s).abs() <= 1e-9 * s.max(1.0));
        }
    }

    #[test]
    fn whole_numbers_are_accepted_exactly_within_their_range(v in any::<i64>()) {
        let text = v.to_string();
        prop_assert_eq!(flags::tick_hz(&text).is_ok(), (1..=MAX_PREVIEW_TICK_HZ as i64).contains(&v));
        prop_assert_eq!(flags::telemetry_hz(&text).is_ok(), (1..=MAX_TELEMETRY_HZ as i64).contains(&v));
        prop_assert_eq!(flags::timeout_ms(&text).is_ok(), (1..=MAX_TIMEOUT_MS as i64).contains(&v));
    }
}
