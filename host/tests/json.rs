//! `--json` on every command: one JSON document on standard output, in the
//! shape the README documents.

mod support;

use std::process::{Command, Output};

use serde_json::Value;
use support::PtyDevice;

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(args)
        .output()
        .expect("run helmsman")
}

/// The one JSON document a successful command printed.
fn json(args: &[&str]) -> Value {
    let o = helmsman(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: {e}: {}", String::from_utf8_lossy(&o.stdout)))
}

#[test]
fn the_one_shot_commands_report_the_state_they_leave() {
    let dev = PtyDevice::start();
    let p = dev.path.as_str();
    let v = json(&["estop", "--port", p, "--json"]);
    assert_eq!(v["command"], "estop", "{v:#}");
    assert_eq!(v["state"], "Faulted", "{v:#}");
    assert!(v["fault"].as_str().unwrap().contains("emergency"), "{v:#}");
    assert_eq!(v["port"], p);
    let v = json(&["clear", "--port", p, "--json"]);
    assert_eq!(
        (v["command"].as_str(), v["state"].as_str()),
        (Some("clear"), Some("Idle")),
        "{v:#}"
    );
    assert_eq!(v["fault"], Value::Null);
    let v = json(&["stop", "--port", p, "--json"]);
    assert_eq!(
        (v["command"].as_str(), v["state"].as_str()),
        (Some("stop"), Some("Idle")),
        "{v:#}"
    );
}

#[test]
fn set_reports_the_fields_it_held_and_how_it_ended() {
    let dev = PtyDevice::start();
    let v = json(&[
        "set", "--port", &dev.path, "--y", "5 mT", "--for", "0.2 s", "--json",
    ]);
    assert_eq!(
        v["fields_mt"],
        serde_json::json!({ "x": 0.0, "y": 5.0, "z": 0.0 }),
        "{v:#}"
    );
    assert!(v["held_s"].as_f64().unwrap() >= 0.2, "{v:#}");
    assert_eq!(v["stopped_by"], Value::Null);
    assert_eq!(v["ramped_down"], true);
    assert_eq!(v["state"], "Idle");
}

#[test]
fn plot_and_the_demo_list_print_json() {
    let dir = std::env::temp_dir().join(format!("helmsman-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("s.toml");
    std::fs::write(&script, "[[step]]\nduration = \"0.5 s\"\ny = \"5 mT\"\n").unwrap();
    let out = dir.join("s.svg");
    let v = json(&[
        "plot",
        script.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(v["output"], out.to_str().unwrap(), "{v:#}");
    assert_eq!(v["duration_s"], 0.5);
    assert!(out.exists());
    let v = json(&["demo", "--list", "--json"]);
    let names: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert!(names.contains(&"crawl"), "{v:#}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn status_reports_the_devices_timing_and_receive_counters() {
    let dev = PtyDevice::start();
    let v = json(&["status", "--port", &dev.path, "--json"]);
    for key in [
        "further_faults",
        "tick_backlog",
        "worst_tick_backlog",
        "rx_overflows",
        "rx_errors",
    ] {
        assert_eq!(v[key], 0, "{key} of a fresh device: {v:#}");
    }
    let o = helmsman(&["status", "--port", &dev.path]);
    let text = String::from_utf8_lossy(&o.stdout);
    for line in ["current ", "heating ", "timing ", "receiver "] {
        assert!(text.contains(line), "no {line:?} line in:\n{text}");
    }
}
