//! `helmsman --port tcp://HOST:PORT` against `hil-sim serve --tcp ADDR`:
//! the same commands as over a pseudo-terminal, end to end.

mod common;

use common::{helmsman, out_dir, run_args, text, Csv, Sim};

#[test]
fn info_run_and_status_over_tcp() {
    let sim = Sim::serve(&["--tcp", "127.0.0.1:0"]);
    assert!(sim.port.starts_with("tcp://127.0.0.1:"), "{}", sim.port);

    let o = helmsman(&["info", "--port", &sim.port, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["firmware"], "helmsman-sim", "{v:#}");
    assert_eq!(v["port"], sim.port.as_str());

    let dir = out_dir("cli-tcp");
    let script = dir.join("hold.toml");
    std::fs::write(
        &script,
        "[[step]]\nlabel = \"hold\"\nduration = \"0.5 s\"\ny = \"5 mT\"\n",
    )
    .unwrap();
    let record = dir.join("telemetry.csv");
    let o = helmsman(&run_args(
        &script,
        &sim.port,
        record.to_str().unwrap(),
        None,
    ));
    assert!(o.status.success(), "{}", text(&o));
    let csv = Csv::read(&record);
    let by = csv.f64s("by_mt");
    // 0.5 s at 100 Hz telemetry, and the hold reached.
    assert!(by.len() >= 45, "{} samples", by.len());
    assert!(by.iter().any(|&b| (b - 5.0).abs() < 1e-6), "{by:?}");

    // A new connection after the last one closed: the simulator serves one
    // host at a time and takes the next.
    let o = helmsman(&["status", "--port", &sim.port, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["state"], "Idle", "{v:#}");
    sim.finish();
}

#[test]
fn a_tcp_port_nothing_listens_on_is_a_link_failure_with_advice() {
    // Bind and close a listener: its port is then free, with no listener.
    let addr = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let port = format!("tcp://{addr}");
    let o = helmsman(&["status", "--port", &port]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("nothing listens on") && e.contains("hil-sim serve --tcp"),
        "{e}"
    );

    let o = helmsman(&["status", "--port", "tcp://localhost"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no port number"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_tcp_port_another_helmsman_holds_is_named_as_held() {
    let sim = Sim::serve(&["--tcp", "127.0.0.1:0"]);
    let dir = out_dir("cli-tcp-held");
    let (run, _, _) = common::long_run(&dir, "held", &sim.port);
    // The simulator serves one host at a time: a second one is not
    // answered, and the helmsman holding the port is the reason.
    let o = helmsman(&["info", "--port", &sim.port]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("it is held by another helmsman"), "{e}");
    // What the message offers works: a stop through the holder.
    let o = helmsman(&["stop", "--port", &sim.port]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("through"),
        "{}",
        text(&o)
    );
    let _ = common::finish(run, std::time::Duration::from_secs(30));
    sim.finish();
}
