//! Parsers of the `helmsman` command's flag values. Each takes the text as
//! typed and returns the value or one sentence saying what was wrong and
//! what is accepted; none panics, whatever the text. They are used as clap
//! value parsers, so a bad value is refused before anything is opened or
//! sent.

use std::time::Duration;

use helmsman_protocol::limits::MAX_TELEMETRY_HZ;

use crate::gait::units::{self, Kind};

/// The longest `set --for`. Far beyond any one hold on a bench; a longer
/// hold is a `set` without `--for`, ended with Ctrl-C.
pub const MAX_HOLD: Duration = Duration::from_secs(24 * 3600);

/// The highest control tick rate `preview --tick-hz` accepts. Preview times
/// are printed to the microsecond, so faster ticks could not be told apart;
/// every tick is a row, so the preview's size grows with the rate.
pub const MAX_PREVIEW_TICK_HZ: u32 = 1_000_000;

/// The longest reply timeout `--timeout-ms` accepts: a minute without an
/// answer is a dead link, and the device's watchdog is far shorter.
pub const MAX_TIMEOUT_MS: u64 = 60_000;

/// A quantity with its unit; the message, which quotes the text, is made
/// safe to print.
fn quantity(text: &str, kind: Kind) -> Result<f64, String> {
    units::parse(text, kind).map_err(|e| crate::text::printable(&e).into_owned())
}

/// A field for `set --x/--y/--z`: a number of mT (`10`, `-2.5`) or a
/// quantity with its unit as in scripts (`"10 mT"`, `"-0.01 T"`,
/// `"500 uT"`). Refuses what is not a finite field; the axis limits are
/// checked later against the device's own.
pub fn field_mt(text: &str) -> Result<f32, String> {
    let t = text.trim();
    let mt = match t.parse::<f64>() {
        Ok(v) => v,
        Err(_) => quantity(t, Kind::Field)?,
    };
    // `f64::from_str` also reads "NaN" and "inf"; f32 overflows to inf.
    let v = mt as f32;
    if !mt.is_finite() || !v.is_finite() {
        return Err(format!(
            "\"{}\" is not a finite field; give mT as a number (10, -2.5) or with a unit (\"10 mT\")",
            text.escape_debug()
        ));
    }
    Ok(v)
}

/// A hold time for `set --for`: a time with its unit (`"2 s"`, `"500 ms"`),
/// more than zero and at most [`MAX_HOLD`].
pub fn hold(text: &str) -> Result<Duration, String> {
    span(
        text,
        "the hold",
        "hold",
        "without --for, `set` holds until Ctrl-C",
    )
}

/// How long `monitor --for` watches: a time with its unit, more than zero
/// and at most [`MAX_HOLD`].
pub fn watch_time(text: &str) -> Result<Duration, String> {
    span(
        text,
        "the time to watch",
        "watch",
        "without --for, `monitor` watches until q or Ctrl-C",
    )
}

/// A time with its unit, more than zero and at most [`MAX_HOLD`]; `what`
/// and `noun` name it in the messages and `otherwise` says what leaving
/// it out does.
fn span(text: &str, what: &str, noun: &str, otherwise: &str) -> Result<Duration, String> {
    let s = quantity(text, Kind::Time)?;
    let shown = crate::text::printable(text.trim()).into_owned();
    // Below a nanosecond a positive time is still no time at all.
    if s < 1e-9 {
        return Err(format!(
            "{what} must be longer than 0 s, not {shown}; {otherwise}"
        ));
    }
    match Duration::try_from_secs_f64(s) {
        Ok(d) if d.is_zero() => Err(format!(
            "{what} must be longer than 0 s, not {shown}; {otherwise}"
        )),
        Ok(d) if d <= MAX_HOLD => Ok(d),
        _ => Err(format!(
            "{shown} is longer than the longest {noun}, 24 h ({} s); {otherwise}",
            MAX_HOLD.as_secs()
        )),
    }
}

/// The most samples `monitor --samples` waits for.
pub const MAX_SAMPLES: u64 = 1_000_000_000;

/// A number of samples for `monitor --samples`: 1 to [`MAX_SAMPLES`].
pub fn sample_count(text: &str) -> Result<u64, String> {
    integer_in(text, 1u64, MAX_SAMPLES, " samples")
}

/// A whole number between `lo` and `hi` inclusive; `unit` follows the
/// range in the message.
fn integer_in<T>(text: &str, lo: T, hi: T, unit: &str) -> Result<T, String>
where
    T: TryFrom<u64> + Into<u64> + Copy + std::fmt::Display,
{
    let range = || format!("between {lo} and {hi}{unit}");
    let t = text.trim();
    let v: u64 = match t.parse::<u64>() {
        Ok(v) => v,
        Err(_) if t.parse::<i128>().is_ok() => {
            return Err(format!("{t} is out of range: must be {}", range()))
        }
        Err(_) => {
            return Err(format!(
                "\"{}\" is not a whole number: must be {}",
                text.escape_debug(),
                range()
            ))
        }
    };
    if v < lo.into() || v > hi.into() {
        return Err(format!("{v} is out of range: must be {}", range()));
    }
    T::try_from(v).map_err(|_| format!("{v} is out of range: must be {}", range()))
}

/// A control tick rate for `preview --tick-hz`: 1 to
/// [`MAX_PREVIEW_TICK_HZ`] Hz, a whole number.
pub fn tick_hz(text: &str) -> Result<u32, String> {
    integer_in(text, 1u32, MAX_PREVIEW_TICK_HZ, " Hz")
}

/// A telemetry rate for `run --telemetry-hz`: 1 to the protocol's
/// `MAX_TELEMETRY_HZ`, a whole number.
pub fn telemetry_hz(text: &str) -> Result<u16, String> {
    integer_in(text, 1u16, MAX_TELEMETRY_HZ, " Hz (MAX_TELEMETRY_HZ)")
}

/// A reply timeout for `--timeout-ms`: 1 to [`MAX_TIMEOUT_MS`] ms.
pub fn timeout_ms(text: &str) -> Result<u64, String> {
    integer_in(text, 1u64, MAX_TIMEOUT_MS, " ms")
}

/// A baud rate for `--baud`: a positive whole number.
pub fn baud(text: &str) -> Result<u32, String> {
    integer_in(text, 1u32, u32::MAX, "")
}

/// A device port for `--port`: a serial port or `tcp://HOST:PORT`, kept as
/// typed. Only an empty (or all blank) one is refused here: no device is
/// there, and saying the port does not exist would hide the typo that
/// made it empty (an unset variable in `--port "$PORT"`).
pub fn port(text: &str) -> Result<String, String> {
    if text.trim().is_empty() {
        return Err(
            "the port is empty; give a serial port (/dev/ttyACM0), a pty (/dev/pts/3) or \
             tcp://HOST:PORT, or leave --port out for the default"
                .to_owned(),
        );
    }
    Ok(text.to_owned())
}

/// A down-sampling rate for `preview --rate`: a positive number of Hz
/// (`100`) or a frequency with its unit (`"100 Hz"`, `"1 kHz"`).
pub fn rate_hz(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let hz = match t.parse::<f64>() {
        Ok(v) => v,
        Err(_) => quantity(t, Kind::Frequency)?,
    };
    if !(hz.is_finite() && hz > 0.0) {
        return Err(format!(
            "\"{}\" is not a positive, finite rate; give Hz as a number (100) or with a unit (\"100 Hz\")",
            text.escape_debug()
        ));
    }
    Ok(hz)
}

/// A tolerance for `check --tolerance` and `preview --tolerance`: a
/// percentage above 0 and at most 100 (`10`, `"2.5 %"`), returned as a
/// share (0.1, 0.025).
pub fn tolerance(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let number = t.strip_suffix('%').unwrap_or(t).trim_end();
    match number.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 100.0 => Ok(v / 100.0),
        _ => Err(format!(
            "\"{}\" is not a tolerance: give a percentage above 0 and at most 100 (10, \"2.5 %\")",
            crate::text::printable(t)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_take_a_bare_number_of_mt_or_a_quantity_with_its_unit() {
        assert_eq!(field_mt("10"), Ok(10.0));
        assert_eq!(field_mt("-25.1"), Ok(-25.1));
        assert_eq!(field_mt("10 mT"), Ok(10.0));
        assert_eq!(field_mt("-0.01 T"), Ok(-10.0));
        for bad in ["NaN", "inf", "-inf", "1e39", "10 s", "", "mT"] {
            assert!(field_mt(bad).is_err(), "{bad}");
        }
        assert!(field_mt("NaN").unwrap_err().contains("not a finite field"));
    }

    #[test]
    fn holds_are_positive_and_bounded() {
        assert_eq!(hold("2 s"), Ok(Duration::from_secs(2)));
        assert_eq!(hold("500 ms"), Ok(Duration::from_millis(500)));
        assert!(hold("-1s").unwrap_err().contains("longer than 0 s"));
        assert!(hold("0 s").is_err());
        assert!(hold("1e-300 s").is_err());
        assert!(hold("1e30 s").unwrap_err().contains("longest hold"));
        assert!(hold("2").unwrap_err().contains("no unit"));
    }

    #[test]
    fn integers_name_their_range() {
        assert_eq!(tick_hz("10000"), Ok(10_000));
        assert!(tick_hz("0")
            .unwrap_err()
            .contains("between 1 and 1000000 Hz"));
        assert!(tick_hz("4294967295").unwrap_err().contains("out of range"));
        assert!(tick_hz("-3").unwrap_err().contains("out of range"));
        assert!(tick_hz("2.5").unwrap_err().contains("not a whole number"));
        assert!(telemetry_hz("0").is_err());
        assert_eq!(telemetry_hz("1000"), Ok(1000));
        assert!(telemetry_hz("1001").is_err());
        assert!(timeout_ms("0").is_err());
        assert!(baud("0").is_err());
    }

    #[test]
    fn a_monitors_bounds_are_checked_and_say_what_leaving_them_out_does() {
        assert_eq!(watch_time("2 s"), Ok(Duration::from_secs(2)));
        let e = watch_time("0 s").unwrap_err();
        assert!(
            e.contains("the time to watch") && e.contains("`monitor`"),
            "{e}"
        );
        let e = watch_time("90000 s").unwrap_err();
        assert!(e.contains("longest watch"), "{e}");
        assert!(watch_time("5").is_err(), "a time needs its unit");
        assert_eq!(sample_count("1"), Ok(1));
        assert_eq!(sample_count("1000000000"), Ok(MAX_SAMPLES));
        for bad in ["0", "-1", "1000000001", "1.5", "many"] {
            assert!(sample_count(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn tolerances_are_percentages() {
        assert_eq!(tolerance("10"), Ok(0.1));
        assert_eq!(tolerance("2.5 %"), Ok(0.025));
        assert_eq!(tolerance("100%"), Ok(1.0));
        for bad in ["0", "-5", "101", "NaN", "inf", "", "%", "ten"] {
            assert!(tolerance(bad).unwrap_err().contains("percentage"), "{bad}");
        }
    }
}
