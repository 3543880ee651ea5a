//! Where the device is when `--port` is not given: the `HELMSMAN_PORT`
//! environment variable, then `port` in the configuration file
//! (`$XDG_CONFIG_HOME/helmsman/config.toml`, or
//! `~/.config/helmsman/config.toml` when `XDG_CONFIG_HOME` is unset or
//! empty). A flag beats the variable, which beats the file.
//!
//! ```
//! use helmsman_host::settings::{port, Source};
//! let p = port(Some("/dev/ttyACM0".into()), Some("/dev/ttyUSB1".into()), None).unwrap();
//! assert_eq!(p, ("/dev/ttyACM0".to_owned(), Source::Flag));
//! ```

use std::path::{Path, PathBuf};

/// The environment variable naming the default port.
pub const PORT_VAR: &str = "HELMSMAN_PORT";

/// Where a port came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// `--port`.
    Flag,
    /// [`PORT_VAR`].
    Env,
    /// The configuration file at this path.
    File(PathBuf),
}

/// The contents of the configuration file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    /// The default port.
    port: Option<String>,
}

/// Why no port could be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// None of the three places names a port.
    #[error(
        "no port given: pass --port (e.g. --port /dev/ttyACM0), set {PORT_VAR}, or write port = \"/dev/ttyACM0\" in {}",
        crate::text::printable(&.config.display().to_string())
    )]
    NoPort {
        /// The configuration file looked for.
        config: PathBuf,
    },
    /// The configuration file is there but wrong.
    #[error("{}:{line}:{column}: {message}", crate::text::printable(&.path.display().to_string()))]
    BadFile {
        /// The file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// Column, from 1.
        column: usize,
        /// What is wrong.
        message: String,
    },
}

/// The configuration file's path: under `XDG_CONFIG_HOME` when it is set
/// and absolute (the XDG rule: a relative one is ignored), else under
/// `HOME/.config`; `None` with neither.
pub fn config_path() -> Option<PathBuf> {
    let xdg = std::env::var_os("XDG_CONFIG_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute());
    let base = xdg.or_else(|| {
        std::env::var_os("HOME")
            .filter(|h| !h.is_empty())
            .map(|h| PathBuf::from(h).join(".config"))
    })?;
    Some(base.join("helmsman").join("config.toml"))
}

/// The port `port` in the file at `path`, if the file exists; a file that
/// cannot be read or parsed is an error with its line and column.
pub fn port_in_file(path: &Path) -> Result<Option<String>, SettingsError> {
    let bad = |line, column, message: String| SettingsError::BadFile {
        path: path.to_owned(),
        line,
        column,
        message,
    };
    let text = match std::fs::read(path) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let (line, column) = helmsman_gait::text::position_of_byte(e.as_bytes(), at);
            bad(line, column, format!("not UTF-8 text (byte {at} is not)"))
        })?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(bad(1, 1, format!("cannot read it: {e}"))),
    };
    let file: File = toml::from_str(&text).map_err(|e| {
        let offset = e.span().map_or(0, |s| s.start).min(text.len());
        let before = &text[..floor_boundary(&text, offset)];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        bad(
            line,
            column,
            crate::text::printable(e.message().trim()).into_owned(),
        )
    })?;
    match file.port {
        Some(p) if p.trim().is_empty() => {
            let offset = text.find("port").unwrap_or(0);
            let before = &text[..offset];
            Err(bad(
                before.matches('\n').count() + 1,
                before.rsplit('\n').next().unwrap_or("").chars().count() + 1,
                "`port` is empty; give the device's port, e.g. port = \"/dev/ttyACM0\"".into(),
            ))
        }
        p => Ok(p),
    }
}

fn floor_boundary(text: &str, mut offset: usize) -> usize {
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

/// The port to use: `flag`, else `env` (the value of [`PORT_VAR`]; an
/// empty one counts as unset), else the file at `config` (usually
/// [`config_path`]).
pub fn port(
    flag: Option<String>,
    env: Option<String>,
    config: Option<&Path>,
) -> Result<(String, Source), SettingsError> {
    if let Some(p) = flag {
        return Ok((p, Source::Flag));
    }
    if let Some(p) = env.filter(|p| !p.trim().is_empty()) {
        return Ok((p, Source::Env));
    }
    let shown = config.map_or_else(
        || PathBuf::from("~/.config/helmsman/config.toml"),
        Path::to_owned,
    );
    if let Some(path) = config {
        if let Some(p) = port_in_file(path)? {
            return Ok((p, Source::File(path.to_owned())));
        }
    }
    Err(SettingsError::NoPort { config: shown })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, text: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("helmsman-settings-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("config.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn the_flag_beats_the_variable_which_beats_the_file() {
        let f = file("order", "port = \"/dev/from-file\"\n");
        let flag = Some("/dev/from-flag".to_owned());
        let env = Some("/dev/from-env".to_owned());
        assert_eq!(port(flag, env.clone(), Some(&f)).unwrap().1, Source::Flag);
        assert_eq!(
            port(None, env, Some(&f)).unwrap(),
            ("/dev/from-env".to_owned(), Source::Env)
        );
        assert_eq!(
            port(None, Some(String::new()), Some(&f)).unwrap(),
            ("/dev/from-file".to_owned(), Source::File(f.clone()))
        );
        let missing = f.with_file_name("absent.toml");
        let e = port(None, None, Some(&missing)).unwrap_err().to_string();
        assert!(
            e.contains("--port") && e.contains(PORT_VAR) && e.contains("absent.toml"),
            "{e}"
        );
    }

    #[test]
    fn a_bad_file_is_refused_with_its_line_and_column() {
        let f = file("bad", "# the rig\nport = 3\n");
        let e = port(None, None, Some(&f)).unwrap_err().to_string();
        assert!(e.contains("config.toml:2:8: "), "{e}");
        let f = file("unknown", "port = \"/dev/x\"\nbaud = 9600\n");
        let e = port(None, None, Some(&f)).unwrap_err().to_string();
        assert!(e.contains("config.toml:2:1: ") && e.contains("baud"), "{e}");
        let f = file("empty", "\nport = \"\"\n");
        let e = port(None, None, Some(&f)).unwrap_err().to_string();
        assert!(e.contains("config.toml:2:1: `port` is empty"), "{e}");
        // A byte that is not UTF-8 is pointed at where it is.
        let f = file("latin1", "");
        std::fs::write(&f, b"# rig\nport = \"/dev/tty\xe9\"\n").unwrap();
        let e = port(None, None, Some(&f)).unwrap_err().to_string();
        assert!(
            e.contains("config.toml:2:17: not UTF-8 text (byte 22 is not)"),
            "{e}"
        );
    }
}
