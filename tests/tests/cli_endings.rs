//! Every way a `helmsman run` or `set` can end early, against `hil-sim
//! serve` over a pseudo-terminal: SIGTERM, SIGHUP and SIGINT, the device
//! vanishing, the recording's disk filling. Each time the recording and the
//! plot hold what arrived, the fields are ramped down from the host where
//! the link still works (the device is then idle with no fault latched, so
//! it was not its watchdog), and the last words say how it ended.

mod common;

use std::io::BufRead;
use std::path::Path;
use std::process::{Child, Command};
use std::time::Duration;

use common::{
    finish, helmsman, long_run, out_dir, run_args, spawn, text, wait_for, Csv, Sim, LONG,
};

/// Sends `signal` (`TERM`, `HUP`, `INT`) the way a user does.
fn kill(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .expect("run kill");
    assert!(ok.success(), "kill -{signal}");
}

/// The device is idle, at zero, with no fault: the host ramped it down.
fn ramped_down_by_the_host(port: &str) {
    let o = helmsman(&["status", "--port", port, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).expect("status JSON");
    assert_eq!(s["state"], "Idle", "{s}");
    assert!(s["fault"].is_null(), "a fault latched (the watchdog?): {s}");
    assert_eq!(s["setpoint_mt"], serde_json::json!([0.0, 0.0, 0.0]), "{s}");
}

/// The recording holds the program playing and, last, the ramped-down idle.
fn recorded_a_ramp_down(path: &Path) -> usize {
    let csv = Csv::read(path);
    let state = csv.col("state");
    let by = csv.f64s("by_mt");
    assert!(
        csv.rows
            .iter()
            .zip(&by)
            .any(|(r, &b)| r[state] == "Running" && b == 5.0),
        "the program was recorded playing"
    );
    // Stopped early, by the device's own clock: the 30 s hold was not
    // played to its end.
    let t = csv.f64s("t_s");
    let played = csv
        .rows
        .iter()
        .zip(&t)
        .filter(|(r, _)| r[state] == "Running")
        .map(|(_, &t)| t)
        .fold(0.0, f64::max);
    assert!(played < 20.0, "ran on to {played} s of the 30 s hold");
    let last = csv.rows.last().expect("rows");
    assert_eq!(last[state], "Idle", "{last:?}");
    assert_eq!(*by.last().unwrap(), 0.0);
    csv.rows.len()
}

#[test]
fn stop_signals_during_a_run_ramp_down_and_keep_the_recording_and_the_plot() {
    let dir = out_dir("endings-signals");
    let sim = Sim::serve(&[]);
    for (signal, code, name) in [
        ("TERM", 143, "SIGTERM"),
        ("HUP", 129, "SIGHUP"),
        ("INT", 130, "SIGINT"),
    ] {
        let (child, record, plot) = long_run(&dir, signal, &sim.port);
        kill(&child, signal);
        let o = finish(child, Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(code), "{signal}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("stopped by {name}")) && err.contains("ramped down"),
            "{signal}: {err}"
        );
        assert!(err.contains("telemetry:") && err.contains("plot:"), "{err}");
        let rows = recorded_a_ramp_down(&record);
        assert!(
            err.contains(&format!("({rows} samples)")),
            "the count said is the count written: {err}"
        );
        let svg = std::fs::read_to_string(&plot).expect("the plot was written");
        assert!(svg.contains("<svg"), "{signal}");
        ramped_down_by_the_host(&sim.port);
    }
    sim.finish();
}

#[test]
fn sigterm_during_set_ramps_down() {
    let sim = Sim::serve(&[]);
    let mut child = spawn(&["set", "--port", &sim.port, "--y", "10"]);
    // It says so once the field is on.
    let stderr = child.stderr.take().expect("stderr");
    let mut lines = std::io::BufReader::new(stderr).lines();
    let said = lines.next().and_then(Result::ok).unwrap_or_default();
    assert!(said.starts_with("holding"), "{said:?}");
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "TERM");
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let o = finish(child, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(143), "{rest:?}");
    let rest = rest.join("\n");
    assert!(
        rest.contains("SIGTERM: ramping down") && rest.contains("ramped down"),
        "{rest}"
    );
    ramped_down_by_the_host(&sim.port);
    sim.finish();
}

#[test]
fn a_device_that_vanishes_mid_run_leaves_the_recording_and_the_plot() {
    let dir = out_dir("endings-link");
    let script = dir.join("long.toml");
    std::fs::write(&script, LONG).unwrap();
    let record = dir.join("t.csv");
    let plot = dir.join("t.svg");
    let sim = Sim::serve(&[]);
    let mut args = run_args(&script, &sim.port, record.to_str().unwrap(), Some(&plot));
    args.push("--json");
    let child = spawn(&args);
    wait_for(&record);
    std::thread::sleep(Duration::from_millis(800));
    drop(sim); // kills the simulator: its pty closes
    let o = finish(child, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("disconnected") && err.contains("watchdog"),
        "{err}"
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    let samples = summary["samples"].as_u64().unwrap_or(0);
    assert!(samples >= 20, "{summary}");
    let csv = Csv::read(&record);
    assert_eq!(
        csv.rows.len() as u64,
        samples,
        "every sample is in the recording"
    );
    assert!(csv.f64s("by_mt").contains(&5.0));
    let svg = std::fs::read_to_string(&plot).expect("the plot was written");
    assert!(svg.contains("<svg"));
}

#[test]
fn a_recording_that_fails_mid_run_stops_the_run_with_a_ramp_down() {
    let dir = out_dir("endings-disk");
    let script = dir.join("long.toml");
    std::fs::write(&script, LONG).unwrap();
    let plot = dir.join("t.svg");
    let sim = Sim::serve(&[]);
    let mut args = run_args(&script, &sim.port, "/dev/full", Some(&plot));
    args.push("--json");
    let child = spawn(&args);
    let o = finish(child, Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("/dev/full") && err.contains("No space left"),
        "{err}"
    );
    assert!(err.contains("free space"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert_eq!(
        summary["outcome"], "stopped because the recording failed; fields ramped down",
        "{summary}"
    );
    // Stopped early, by the device's clock: the 30 s hold at the default
    // 100 samples a second would have given some 3000 samples.
    let samples = summary["samples"].as_u64().unwrap_or(u64::MAX);
    assert!(samples < 2000, "the run went on: {summary}");
    assert!(std::fs::read_to_string(&plot)
        .expect("plot")
        .contains("<svg"));
    ramped_down_by_the_host(&sim.port);
    sim.finish();
}
