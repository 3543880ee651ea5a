//! The `hil-sim` subcommands, one module each: its clap `Args` and `run`.

use std::io::Write as _;

/// Prints a line to standard output, or returns from the calling command
/// with [`StdoutClosed`] when no one reads it any more (`| head -1`):
/// `println!` would panic there. `main` ends such a command quietly.
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::print(format_args!("{}\n", format_args!($($t)*)))?
    };
}

/// Prints a line to standard error, ignoring a stream that is gone: a
/// warning that cannot be shown must not end a command (`eprintln!` would
/// panic).
macro_rules! note {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

pub mod bench;
pub mod coil;
pub mod critical;
pub mod energy;
pub mod field;
pub mod run;
pub mod scenes;
pub mod serve;
pub mod sweep;
pub mod threshold;

/// Standard output was closed by its reader (a pipe into `head` or `true`):
/// the command stops printing, and the program ends with success and no
/// message, as a reader that takes only the first lines expects.
#[derive(Debug, thiserror::Error)]
#[error("standard output is closed")]
pub struct StdoutClosed;

/// Writes `args` to standard output: a closed pipe is [`StdoutClosed`], any
/// other failure an error that says what failed.
pub fn print(args: std::fmt::Arguments<'_>) -> anyhow::Result<()> {
    match std::io::stdout().lock().write_fmt(args) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow::anyhow!("cannot write to standard output: {e}")),
    }
}

/// Whether `e` is (or was caused by) a closed standard output.
pub fn is_stdout_closed(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<StdoutClosed>())
}

/// `s` with its control characters escaped, for names and paths that come
/// from the user's files: a scene named with an escape sequence must not
/// reach the terminal as one.
pub fn shown(s: &str) -> String {
    helmsman_gait::text::printable(s).into_owned()
}

/// The longest a scene name may run in a directory name [`path_part`]
/// makes of it, in bytes: with a prefix such as `run-` it stays well
/// inside the 255 bytes a file name may have.
pub const MAX_PATH_PART: usize = 64;

/// `s` made fit to be one component of a path, for a default output
/// directory named after a scene (`out/run-NAME`): control characters and
/// path separators become `_` (a name cannot then reach outside the
/// directory it is put in, nor name a directory below it), a long name is
/// cut at [`MAX_PATH_PART`] bytes, and an empty one is `unnamed`.
pub fn path_part(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        let c = if c.is_control() || c == '/' || c == '\\' {
            '_'
        } else {
            c
        };
        if out.len() + c.len_utf8() > MAX_PATH_PART {
            break;
        }
        out.push(c);
    }
    if out.is_empty() {
        out.push_str("unnamed");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_part_is_one_component_of_bounded_length() {
        assert_eq!(path_part("crawl"), "crawl");
        assert_eq!(path_part("a\u{1b}[2J\nb"), "a_[2J_b");
        assert_eq!(path_part("../../x"), ".._.._x");
        assert_eq!(path_part("a\\b"), "a_b");
        assert_eq!(path_part(""), "unnamed");
        let long = path_part(&"µ".repeat(100));
        assert_eq!(long.len(), MAX_PATH_PART);
        assert!(long.chars().all(|c| c == 'µ'));
        let odd = path_part(&format!("x{}", "µ".repeat(100)));
        assert_eq!(odd.len(), MAX_PATH_PART - 1, "cut at a character's edge");
    }
}
