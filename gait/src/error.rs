//! Errors of a gait script, each pointing at `file:line:column`.

use std::fmt;
use std::ops::Range;

/// Where in a script something is: 1-based line and column (in characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column, from 1, counted in characters.
    pub column: usize,
}

impl Location {
    /// The location of byte `offset` in `text` (clamped to its end).
    pub fn of(text: &str, offset: usize) -> Location {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = text[line_start..offset].chars().count() + 1;
        Location { line, column }
    }
}

/// One problem found in a script.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Diagnostic {
    /// Where the script came from (a file name, or e.g. `<stdin>`).
    pub origin: String,
    /// Where the offending value starts.
    pub location: Location,
    /// What is wrong and, where it helps, what to write instead.
    pub message: String,
    /// The rig limit the value breaks, by its name in the protocol crate
    /// (e.g. `FIELD_LIMIT_MT[x] = 30 mT`), when the problem is a limit.
    pub limit: Option<String>,
}

impl Diagnostic {
    /// A diagnostic at byte range `span` of `text`.
    pub fn at(origin: &str, text: &str, span: Range<usize>, message: impl Into<String>) -> Self {
        Diagnostic {
            origin: origin.to_owned(),
            location: Location::of(text, span.start),
            message: message.into(),
            limit: None,
        }
    }

    /// The same diagnostic, naming the limit it breaks.
    pub fn with_limit(mut self, limit: Option<String>) -> Self {
        self.limit = limit;
        self
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The message quotes the script's text and the origin is a file
        // name: either may hold control characters.
        write!(
            f,
            "{}:{}:{}: {}",
            crate::text::printable(&self.origin),
            self.location.line,
            self.location.column,
            crate::text::printable(&self.message)
        )?;
        if let Some(limit) = &self.limit {
            write!(f, " (limit {limit})")?;
        }
        Ok(())
    }
}

/// Why a script was refused: every problem found, in the order of the text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct GaitError {
    /// The problems, at least one.
    pub diagnostics: Vec<Diagnostic>,
}

impl fmt::Display for GaitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locations_count_lines_and_characters() {
        let text = "a = 1\nµb = 2\n";
        assert_eq!(Location::of(text, 0), Location { line: 1, column: 1 });
        let b = text.find('b').unwrap();
        assert_eq!(Location::of(text, b), Location { line: 2, column: 2 });
        assert_eq!(Location::of(text, 999).line, 3);
    }
}
