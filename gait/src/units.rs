//! Quantities with their unit written in the text: `"24 mT"`, `"2 Hz"`,
//! `"180 deg"`, `"0.75 s"`.
//!
//! A bare number is refused on purpose: a script that says `24` could mean
//! mT or T, and the difference is a factor of a thousand in coil current.

/// What a quantity measures, with the units accepted for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Magnetic flux density, returned in mT.
    Field,
    /// Frequency, returned in Hz.
    Frequency,
    /// Angle, returned in degrees.
    Angle,
    /// Time, returned in seconds.
    Time,
}

impl Kind {
    /// The units accepted for this kind and their factor to the returned unit.
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Kind::Field => &[("mT", 1.0), ("T", 1e3), ("uT", 1e-3), ("µT", 1e-3)],
            Kind::Frequency => &[("Hz", 1.0), ("kHz", 1e3), ("mHz", 1e-3)],
            Kind::Angle => &[
                ("deg", 1.0),
                ("°", 1.0),
                ("rad", 180.0 / std::f64::consts::PI),
            ],
            Kind::Time => &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("min", 60.0)],
        }
    }

    /// The unit an example of this kind is written in (`mT`, `Hz`, ...).
    pub fn example_unit(self) -> &'static str {
        match self {
            Kind::Field => "mT",
            Kind::Frequency => "Hz",
            Kind::Angle => "deg",
            Kind::Time => "s",
        }
    }

    /// A short name of the kind with an example, for error messages.
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Field => "a magnetic field such as \"24 mT\" (units: mT, T, uT)",
            Kind::Frequency => "a frequency such as \"2 Hz\" (units: Hz, kHz, mHz)",
            Kind::Angle => "an angle such as \"180 deg\" (units: deg, rad)",
            Kind::Time => "a time such as \"0.75 s\" (units: s, ms, us, min)",
        }
    }
}

/// Parses `text` as a quantity of `kind` and returns its value in the kind's
/// base unit (mT, Hz, deg or s). The error is a message for the user.
pub fn parse(text: &str, kind: Kind) -> Result<f64, String> {
    let text = text.trim();
    let split = text
        .char_indices()
        .find(|&(i, c)| {
            // The number ends where the unit starts: a letter or a symbol,
            // except an exponent `e`/`E` directly followed by a digit or sign.
            let exponent = (c == 'e' || c == 'E')
                && i > 0
                && text[i + 1..]
                    .chars()
                    .next()
                    .is_some_and(|n| n.is_ascii_digit() || n == '-' || n == '+');
            !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+' || exponent)
        })
        .map_or(text.len(), |(i, _)| i);
    let (number, unit) = (text[..split].trim(), text[split..].trim());
    if number.is_empty() {
        return Err(format!("expected {}, got \"{text}\"", kind.describe()));
    }
    let value: f64 = number
        .parse()
        .map_err(|_| format!("\"{number}\" is not a number; expected {}", kind.describe()))?;
    if unit.is_empty() {
        return Err(format!(
            "\"{text}\" has no unit; write it, e.g. {}",
            kind.describe()
        ));
    }
    let factor = kind
        .units()
        .iter()
        .find(|(name, _)| *name == unit)
        .map(|&(_, f)| f)
        .ok_or_else(|| format!("unknown unit \"{unit}\"; expected {}", kind.describe()))?;
    let v = value * factor;
    if !v.is_finite() {
        return Err(format!("\"{text}\" is not a finite value"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_to_the_base_unit() {
        assert_eq!(parse("24 mT", Kind::Field), Ok(24.0));
        assert_eq!(parse("-0.03 T", Kind::Field), Ok(-30.0));
        assert_eq!(parse("500uT", Kind::Field), Ok(0.5));
        assert_eq!(parse("2 Hz", Kind::Frequency), Ok(2.0));
        assert_eq!(parse("180 deg", Kind::Angle), Ok(180.0));
        assert!((parse("3.141592653589793 rad", Kind::Angle).unwrap() - 180.0).abs() < 1e-9);
        assert_eq!(parse("750 ms", Kind::Time), Ok(0.75));
        assert_eq!(parse("1e-3 s", Kind::Time), Ok(0.001));
    }

    #[test]
    fn missing_or_wrong_units_are_refused() {
        assert!(parse("24", Kind::Field).unwrap_err().contains("no unit"));
        assert!(parse("2 s", Kind::Field)
            .unwrap_err()
            .contains("unknown unit \"s\""));
        assert!(parse("mT", Kind::Field).is_err());
        assert!(parse("1.2.3 mT", Kind::Field)
            .unwrap_err()
            .contains("not a number"));
    }
}
