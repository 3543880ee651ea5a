//! Text from scripts, file names and devices made safe to print: control
//! characters (escape sequences, carriage returns, bells) would otherwise
//! reach the terminal and redraw, hide or forge what it shows.

use std::borrow::Cow;

/// `s` with every control character written as an escape (`\u{1b}`, `\r`,
/// `\t`, ...); unchanged, and not copied, when it has none.
pub fn printable(s: &str) -> Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if c.is_control() {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert!(matches!(printable("µ crawl 10 mT"), Cow::Borrowed(_)));
        assert_eq!(printable("a\u{1b}[2Jb\r\u{7}"), "a\\u{1b}[2Jb\\r\\u{7}");
        assert_eq!(printable("\u{9b}x"), "\\u{9b}x");
    }
}
