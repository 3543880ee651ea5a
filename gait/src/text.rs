//! Text from scripts, file names and devices made safe to print: control
//! characters (escape sequences, carriage returns, bells) would otherwise
//! reach the terminal and redraw, hide or forge what it shows, and the
//! bidirectional-text controls would reorder it (a name ending in U+202E
//! prints the rest of the line backwards).

use std::borrow::Cow;

/// Whether `c` is written as an escape: a control character, or one of
/// the bidirectional-text controls (embeddings, overrides, isolates and
/// marks), which are formatting rather than control characters in Unicode.
fn escaped(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200e}' | '\u{200f}' | '\u{061c}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// `s` with every control character (and bidirectional-text control)
/// written as an escape (`\u{1b}`, `\r`, `\t`, `\u{202e}`, ...); unchanged,
/// and not copied, when it has none.
pub fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(escaped) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if escaped(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// [`printable`] line by line: the line breaks of a message of several lines
/// are kept, every other control character escaped.
pub fn printable_lines(s: &str) -> String {
    s.split('\n').map(printable).collect::<Vec<_>>().join("\n")
}

/// Where the first byte that is not UTF-8 lies in `bytes`: its line and
/// column (both from 1, the column in characters of the valid text before
/// it), from `valid_up_to`, the length of the valid prefix as
/// [`std::str::Utf8Error::valid_up_to`] gives it.
pub fn position_of_byte(bytes: &[u8], valid_up_to: usize) -> (usize, usize) {
    let before = &bytes[..valid_up_to.min(bytes.len())];
    // The prefix is valid UTF-8 by its definition; a caller's wrong length
    // still gives a position rather than a panic.
    let before = String::from_utf8_lossy(before);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert!(matches!(printable("µ crawl 10 mT"), Cow::Borrowed(_)));
        assert_eq!(printable("a\u{1b}[2Jb\r\u{7}"), "a\\u{1b}[2Jb\\r\\u{7}");
        assert_eq!(printable("\u{9b}x"), "\\u{9b}x");
        // The right-to-left override and an isolate; other formatting (a
        // zero-width joiner) is kept.
        assert_eq!(printable("crawl\u{202e}lwarc"), "crawl\\u{202e}lwarc");
        assert_eq!(printable("a\u{2067}b"), "a\\u{2067}b");
        assert!(matches!(printable("a\u{200d}b"), Cow::Borrowed(_)));
    }

    #[test]
    fn a_byte_that_is_not_utf8_is_found_by_line_and_character() {
        // `µ` (two bytes) on line 2, then 0xff after `  a` on line 3.
        let bytes = b"name = \"x\"\n# \xc2\xb5T\n  a\xffb";
        assert_eq!(position_of_byte(bytes, 20), (3, 4));
        assert_eq!(position_of_byte(b"\xff", 0), (1, 1));
        assert_eq!(position_of_byte(b"ab\n", 3), (2, 1));
        // A length past the end is taken as the end.
        assert_eq!(position_of_byte(b"ab", 9), (1, 3));
    }
}
