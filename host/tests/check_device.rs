//! `check` and `preview` against a device: its slew limit, tick and program
//! capacity, from its `Info` with `--port`, else from the firmware's
//! defaults; warnings name the file, line, segment, axis and numbers.

mod support;

use std::path::PathBuf;
use std::process::{Command, Output};

use support::PtyDevice;

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(args)
        .output()
        .expect("run helmsman")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A script written to a fresh directory.
struct Script {
    dir: PathBuf,
    path: PathBuf,
}

impl Script {
    fn new(name: &str, body: &str) -> Script {
        let dir =
            std::env::temp_dir().join(format!("helmsman-check-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, body).unwrap();
        Script { dir, path }
    }

    fn arg(&self) -> &str {
        self.path.to_str().unwrap()
    }
}

impl Drop for Script {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

const BUZZ: &str = "name = \"buzz\"\n\n[[step]]\nlabel = \"buzz\"\nduration = \"0.2 s\"\ny = { square = \"20 mT\", frequency = \"100 Hz\" }\n";

#[test]
fn a_square_the_slew_limit_flattens_is_reported_with_its_numbers() {
    let s = Script::new("buzz", BUZZ);
    let o = helmsman(&["check", s.arg()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    // 5 ms half-periods at the default 500 mT/s: 2.5 mT up, 2.5 mT down.
    let line = e
        .lines()
        .find(|l| l.contains("slew limit"))
        .unwrap_or_else(|| panic!("{e}"));
    assert!(
        line.starts_with(&format!("{}:3:1: warning: segment 0 (buzz), y:", s.arg())),
        "{line}"
    );
    assert!(line.contains("from -20.000 to 20.000 mT reaches only 0.000 to 2.500 mT under the 500 mT/s slew limit"), "{line}");
    // 100 Hz telemetry (run's default) samples a 100 Hz wave at 1x.
    let alias = e
        .lines()
        .find(|l| l.contains("aliases"))
        .unwrap_or_else(|| panic!("{e}"));
    assert!(
        alias.contains("y: the 100 Hz waveform is sampled by 100 Hz telemetry"),
        "{alias}"
    );
    assert!(alias.contains("--telemetry-hz above 200 Hz"), "{alias}");
    assert!(
        text(&o.stdout).contains("warnings  2"),
        "{}",
        text(&o.stdout)
    );

    // Faster telemetry: no aliasing; a looser tolerance than the shortfall
    // (50 % of the swing): no reshaping either.
    let o = helmsman(&[
        "check",
        s.arg(),
        "--telemetry-hz",
        "201",
        "--tolerance",
        "60",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0, "{v:#}");

    let o = helmsman(&["check", s.arg(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = &v["warnings"][0];
    assert_eq!(w["kind"], "reshaped", "{v:#}");
    assert_eq!(w["axis"], "y");
    assert_eq!(w["place"]["line"], 3);
    assert_eq!(w["target_mt"], serde_json::json!([-20.0, 20.0]));
    assert!(
        (w["reached_mt"][1].as_f64().unwrap() - 2.5).abs() < 1e-3,
        "{w}"
    );
    assert_eq!(v["device"]["source"], "the firmware's defaults");
    let program = helmsman_host::gait::parse_file(&s.path).unwrap();
    assert_eq!(v["checksum"], format!("0x{:08x}", program.checksum()));
    assert_eq!(v["device"]["tick_hz"], 10_000);
}

#[test]
fn the_examples_play_as_written() {
    let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    for entry in std::fs::read_dir(examples).unwrap() {
        let path = entry.unwrap().path();
        // `examples/templates/` holds sweep templates, not scripts.
        if !path.is_file() {
            continue;
        }
        let o = helmsman(&["check", path.to_str().unwrap(), "--json"]);
        assert!(
            o.status.success(),
            "{}: {}",
            path.display(),
            text(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["warnings"], serde_json::json!([]), "{}", path.display());
    }
}

#[test]
fn with_a_port_the_devices_tick_and_capacity_are_used() {
    let dev = PtyDevice::start();
    // 1.5 ms is 15 ticks at the firmware's 10 kHz, but 2 at the test
    // device's 1 kHz.
    let s = Script::new(
        "short",
        "[[step]]\nduration = \"1.5 ms\"\nx = \"0 mT\"\n[[step]]\nduration = \"1 s\"\n",
    );
    let o = helmsman(&["check", s.arg()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!text(&o.stderr).contains("warning"), "{}", text(&o.stderr));
    let o = helmsman(&["check", s.arg(), "--port", &dev.path, "--json"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["device"]["tick_hz"], support::TICK_HZ);
    assert_eq!(v["device"]["program_capacity"], support::CAPACITY);
    let w = &v["warnings"][0];
    assert_eq!(w["kind"], "rounded", "{v:#}");
    assert_eq!(w["played_s"], 0.002);
    assert!(
        w["message"]
            .as_str()
            .unwrap()
            .contains("the duration 0.0015 s plays as 0.002 s, whole ticks of the 1000 Hz device"),
        "{w}"
    );

    // One segment more than the device stores: refused, as the upload
    // would be, before anything is sent.
    let many: String = (0..=support::CAPACITY)
        .map(|i| format!("[[step]]\nduration = \"{} ms\"\n", 10 + i))
        .collect();
    let s = Script::new("many", &many);
    let o = helmsman(&["check", s.arg()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let o = helmsman(&["check", s.arg(), "--port", &dev.path]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    assert!(
        e.contains(&format!(
            "the program has {} segments; the device stores at most {}",
            support::CAPACITY + 1,
            support::CAPACITY
        )),
        "{e}"
    );
}

#[test]
fn preview_warns_on_standard_error_and_keeps_its_csv() {
    let s = Script::new("pbuzz", BUZZ);
    let o = helmsman(&["preview", s.arg(), "--csv"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let e = text(&o.stderr);
    assert!(
        e.contains("warning: segment 0 (buzz), y:") && e.contains("reaches only 0.000 to 2.500 mT"),
        "{e}"
    );
    let out = text(&o.stdout);
    assert!(out.starts_with("t_s,bx_mt,by_mt,bz_mt\n"), "{out}");
    // The CSV shows the same triangle: y never leaves 0 to 2.5 mT.
    let peak = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse::<f64>().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!((peak - 2.5).abs() < 1e-3, "{peak}");
}
