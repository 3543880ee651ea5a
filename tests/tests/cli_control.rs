//! A second terminal beside a `helmsman run` or `set` that holds the port,
//! against `hil-sim serve` over a pseudo-terminal: `stop`, `estop`,
//! `status` and `monitor` reach the holder through its control socket,
//! the holder forwards them over its own link and ends as after a stop
//! signal, and without a holder the commands open the port themselves or
//! say why they cannot.

mod common;

use std::io::{BufRead, BufReader};
use std::process::Output;
use std::time::Duration;

use common::{finish, helmsman, long_run, out_dir, spawn, text, Csv, Sim};

/// A command's one JSON document, after checking it succeeded.
fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", text(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

/// The recording held the program playing.
fn recorded_playing(csv: &Csv) {
    let state = csv.col("state");
    let by = csv.f64s("by_mt");
    assert!(
        csv.rows
            .iter()
            .zip(&by)
            .any(|(r, &b)| r[state] == "Running" && b == 5.0),
        "the program was recorded playing"
    );
}

#[test]
fn estop_from_a_second_terminal_ends_a_run_at_once_with_the_fault_recorded() {
    let dir = out_dir("control-estop");
    let sim = Sim::serve(&[]);
    let (run, record, plot) = long_run(&dir, "estop", &sim.port);

    let v = json(&helmsman(&["estop", "--port", &sim.port, "--json"]));
    assert_eq!(v["command"], "estop", "{v:#}");
    assert_eq!(v["state"], "Faulted", "{v:#}");
    assert!(
        v["fault"]
            .as_str()
            .unwrap_or_default()
            .contains("emergency"),
        "{v:#}"
    );
    assert!(
        v["via"]
            .as_str()
            .unwrap_or_default()
            .starts_with("helmsman run"),
        "the running process forwarded it: {v:#}"
    );

    let o = finish(run, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("emergency stop from another terminal"),
        "says what happened: {err}"
    );
    assert!(err.contains("telemetry:") && err.contains("plot:"), "{err}");
    // The fault event takes a number of the device's event counter: no
    // sample is lost for it.
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains(" samples, 0 lost"), "{out}");
    let csv = Csv::read(&record);
    recorded_playing(&csv);
    let last = csv.rows.last().expect("rows");
    assert_eq!(last[csv.col("state")], "Faulted", "{last:?}");
    for axis in ["bx_mt", "by_mt", "bz_mt"] {
        assert_eq!(*csv.f64s(axis).last().unwrap(), 0.0, "{axis}: {last:?}");
    }
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
    // The run is gone, its socket with it: the port is free again.
    let v = json(&helmsman(&["clear", "--port", &sim.port, "--json"]));
    assert_eq!(v["state"], "Idle", "{v:#}");
    sim.finish();
}

#[test]
fn stop_from_a_second_terminal_ramps_a_run_down_and_status_sees_it_running() {
    let dir = out_dir("control-stop");
    let sim = Sim::serve(&[]);
    let (run, record, plot) = long_run(&dir, "stop", &sim.port);

    let v = json(&helmsman(&["status", "--port", &sim.port, "--json"]));
    assert_eq!(v["state"], "Running", "{v:#}");
    assert!(
        v["via"]
            .as_str()
            .unwrap_or_default()
            .starts_with("helmsman run"),
        "{v:#}"
    );

    let v = json(&helmsman(&["stop", "--port", &sim.port, "--json"]));
    assert_eq!(v["command"], "stop", "{v:#}");
    assert_eq!(v["state"], "Idle", "ramped down before the answer: {v:#}");
    assert!(v["fault"].is_null(), "{v:#}");

    let o = finish(run, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(7), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("stopped from another terminal") && err.contains("ramped down"),
        "{err}"
    );
    assert!(err.contains("telemetry:") && err.contains("plot:"), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("stopped from another terminal"), "{out}");
    let csv = Csv::read(&record);
    recorded_playing(&csv);
    let last = csv.rows.last().expect("rows");
    assert_eq!(last[csv.col("state")], "Idle", "{last:?}");
    assert_eq!(*csv.f64s("by_mt").last().unwrap(), 0.0);
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
    // Ramped down by the host, not by the watchdog: idle, no fault, and
    // asked on the port itself now that the run is gone.
    let v = json(&helmsman(&["status", "--port", &sim.port, "--json"]));
    assert_eq!(v["via"], "port", "{v:#}");
    assert_eq!(v["state"], "Idle", "{v:#}");
    assert!(v["fault"].is_null(), "{v:#}");
    sim.finish();
}

#[test]
fn stop_from_a_second_terminal_ends_an_open_ended_set() {
    let sim = Sim::serve(&[]);
    let mut set = spawn(&["set", "--port", &sim.port, "--y", "10", "--json"]);
    let stderr = set.stderr.take().expect("stderr");
    let mut lines = BufReader::new(stderr).lines();
    let said = lines.next().and_then(Result::ok).unwrap_or_default();
    assert!(said.starts_with("holding"), "{said:?}");
    // A monitor beside the hold sees it.
    let m = helmsman(&["monitor", "--port", &sim.port, "--samples", "3"]);
    assert!(m.status.success(), "{}", text(&m));
    let seen = samples(&m);
    assert_eq!(seen.len(), 3, "{}", text(&m));
    let last = seen.last().unwrap();
    assert_eq!(last["state"], "Holding", "{last}");
    assert_eq!(f32s(&last["setpoint_mt"]), [0.0, 10.0, 0.0], "{last}");
    let v = json(&helmsman(&["stop", "--port", &sim.port, "--json"]));
    assert_eq!(v["state"], "Idle", "{v:#}");
    assert!(
        v["via"]
            .as_str()
            .unwrap_or_default()
            .starts_with("helmsman set"),
        "{v:#}"
    );
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let o = finish(set, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(0), "{rest:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("set JSON");
    assert_eq!(v["stopped_by"], "helmsman stop", "{v:#}");
    assert_eq!(v["ramped_down"], true, "{v:#}");
    sim.finish();
}

#[test]
fn without_a_holder_a_stale_socket_is_replaced_and_a_busy_port_is_explained() {
    let sim = Sim::serve(&[]);
    // A socket left by a killed holder: its file, nobody listening.
    let socket = helmsman_host::control::socket_path(&sim.port);
    std::fs::create_dir_all(socket.parent().unwrap()).unwrap();
    let _ = std::fs::remove_file(&socket);
    drop(std::os::unix::net::UnixListener::bind(&socket).expect("bind a socket"));
    assert!(socket.exists());
    // Commands go to the port itself past it...
    let v = json(&helmsman(&["status", "--port", &sim.port, "--json"]));
    assert_eq!(v["via"], "port", "{v:#}");
    // ...and a holder replaces it, then removes its own at exit.
    let o = helmsman(&["set", "--port", &sim.port, "--x", "2", "--for", "0.3 s"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("warning"),
        "{}",
        text(&o)
    );
    assert!(!socket.exists(), "the holder removed its socket");

    // Another program holds the port: no helmsman to ask, and it says so.
    let held = serialport::new(&sim.port, 115_200)
        .open_native()
        .expect("hold the port");
    let o = helmsman(&["estop", "--port", &sim.port]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("in use by another program") && err.contains("no helmsman"),
        "{err}"
    );
    drop(held);
    sim.finish();
}

/// The JSON lines a monitor printed.
fn samples(o: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l:?}")))
        .collect()
}

fn f32s(v: &serde_json::Value) -> Vec<f32> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect()
}

#[test]
fn a_monitor_beside_a_run_gets_the_samples_it_records_until_the_run_ends() {
    let dir = out_dir("control-monitor");
    let sim = Sim::serve(&[]);
    let (run, record, _plot) = long_run(&dir, "monitor", &sim.port);
    // Not a terminal: one JSON line per sample, until the run ends.
    let monitor = spawn(&["monitor", "--port", &sim.port]);
    std::thread::sleep(Duration::from_millis(700));
    let v = json(&helmsman(&["stop", "--port", &sim.port, "--json"]));
    assert_eq!(v["state"], "Idle", "{v:#}");
    let m = finish(monitor, Duration::from_secs(30));
    assert!(m.status.success(), "{}", text(&m));
    let err = String::from_utf8_lossy(&m.stderr);
    assert!(
        err.contains("helmsman run")
            && err.contains("ended")
            && err.contains("stopped from another terminal"),
        "the monitor says the run ended and how: {err}"
    );
    let o = finish(run, Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(7), "{}", text(&o));

    let lines = samples(&m);
    assert!(lines.len() >= 20, "{} samples", lines.len());
    let csv = Csv::read(&record);
    let (tick, state) = (csv.col("tick"), csv.col("state"));
    let rows: std::collections::HashMap<&str, &Vec<String>> =
        csv.rows.iter().map(|r| (r[tick].as_str(), r)).collect();
    let mut compared = 0;
    for s in &lines {
        let t = s["tick"].to_string();
        let row = rows
            .get(t.as_str())
            .unwrap_or_else(|| panic!("tick {t} of the monitor is not in the recording"));
        assert_eq!(s["state"], row[state].as_str(), "{s}");
        let recorded: Vec<f32> = (4..10).map(|c| row[c].parse().unwrap()).collect();
        let mut shown = f32s(&s["setpoint_mt"]);
        shown.extend(f32s(&s["current_a"]));
        assert_eq!(shown, recorded, "tick {t}");
        if s["state"] == "Running" {
            assert_eq!(s["label"], "hold", "{s}");
            let p = s["progress"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&p), "{s}");
            assert_eq!(f32s(&s["setpoint_mt"]), [0.0, 5.0, 0.0], "{s}");
        }
        assert_eq!(
            s["dropped"], 0,
            "a monitor that keeps up misses nothing: {s}"
        );
        compared += 1;
    }
    assert_eq!(compared, lines.len());
    sim.finish();
}

#[test]
fn a_monitor_on_a_free_port_subscribes_itself_and_stops_at_its_bound() {
    let sim = Sim::serve(&[]);
    let o = helmsman(&[
        "monitor",
        "--port",
        &sim.port,
        "--samples",
        "5",
        "--telemetry-hz",
        "50",
        "--json",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let lines = samples(&o);
    assert_eq!(lines.len(), 5, "{}", text(&o));
    let ticks: Vec<u64> = lines.iter().map(|s| s["tick"].as_u64().unwrap()).collect();
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "{ticks:?}");
    for s in &lines {
        assert_eq!(s["state"], "Idle", "{s}");
        assert_eq!(f32s(&s["setpoint_mt"]), [0.0; 3], "{s}");
        assert!(s["fault"].is_null() && s["progress"].is_null(), "{s}");
    }
    // It let go of the port and of the control socket.
    assert!(!helmsman_host::control::socket_path(&sim.port).exists());
    let o = helmsman(&["monitor", "--port", &sim.port, "--for", "0.3 s"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!samples(&o).is_empty(), "{}", text(&o));
    sim.finish();
}
