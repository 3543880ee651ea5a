//! The port when `--port` is not given: `HELMSMAN_PORT`, then `port` in the
//! configuration file; the flag beats the variable, which beats the file.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use support::PtyDevice;

/// `helmsman` with `HELMSMAN_PORT` set to `env` (or unset) and the
/// configuration directory `xdg`.
fn helmsman(args: &[&str], env: Option<&str>, xdg: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_helmsman"));
    c.args(args)
        .env("XDG_CONFIG_HOME", xdg)
        .env_remove("HELMSMAN_PORT");
    if let Some(p) = env {
        c.env("HELMSMAN_PORT", p);
    }
    c.output().expect("run helmsman")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

struct Xdg(PathBuf);

impl Xdg {
    fn new(name: &str, config: Option<&str>) -> Xdg {
        let dir = std::env::temp_dir().join(format!("helmsman-xdg-{}-{name}", std::process::id()));
        std::fs::create_dir_all(dir.join("helmsman")).unwrap();
        if let Some(c) = config {
            std::fs::write(dir.join("helmsman/config.toml"), c).unwrap();
        }
        Xdg(dir)
    }
}

impl Drop for Xdg {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn without_any_port_the_error_names_all_three_places() {
    let xdg = Xdg::new("none", None);
    for cmd in [
        &["info"][..],
        &["status"],
        &["stop"],
        &["estop"],
        &["clear"],
        &["set", "--x", "1"],
    ] {
        let o = helmsman(cmd, None, &xdg.0);
        assert_eq!(o.status.code(), Some(1), "{cmd:?}: {}", text(&o.stderr));
        let e = text(&o.stderr);
        assert!(e.contains("--port") && e.contains("HELMSMAN_PORT"), "{e}");
        assert!(
            e.contains(&xdg.0.join("helmsman/config.toml").display().to_string()),
            "{e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

#[test]
fn the_flag_beats_the_variable_which_beats_the_file() {
    let dev = PtyDevice::start();
    let xdg = Xdg::new(
        "file",
        Some(&format!("# the bench rig\nport = \"{}\"\n", dev.path)),
    );
    // The file alone.
    let o = helmsman(&["info", "--json"], None, &xdg.0);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["port"], dev.path.as_str());
    // The variable over the file.
    let o = helmsman(&["info"], Some("/dev/helmsman-from-env"), &xdg.0);
    assert_eq!(o.status.code(), Some(3));
    assert!(
        text(&o.stderr).contains("no serial port /dev/helmsman-from-env"),
        "{}",
        text(&o.stderr)
    );
    // The flag over both.
    let o = helmsman(
        &["info", "--port", &dev.path],
        Some("/dev/helmsman-from-env"),
        &xdg.0,
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = helmsman(
        &["info", "--port", "/dev/helmsman-from-flag"],
        Some(&dev.path),
        &xdg.0,
    );
    assert!(
        text(&o.stderr).contains("no serial port /dev/helmsman-from-flag"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_bad_configuration_file_is_refused_with_its_line_and_column() {
    let xdg = Xdg::new("bad", Some("# the bench rig\nport = /dev/ttyACM0\n"));
    let o = helmsman(&["status"], None, &xdg.0);
    assert_eq!(o.status.code(), Some(1));
    let e = text(&o.stderr);
    let file = xdg.0.join("helmsman/config.toml").display().to_string();
    assert!(e.starts_with(&format!("error: {file}:2:8: ")), "{e}");
    // The variable is looked at first: the file is not read then.
    let dev = PtyDevice::start();
    let o = helmsman(&["status"], Some(&dev.path), &xdg.0);
    assert!(o.status.success(), "{}", text(&o.stderr));
}
