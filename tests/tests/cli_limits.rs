//! The `helmsman` CLI against `hil-sim serve` over a pseudo-terminal: the
//! device's limits are named when a field is refused, fields just inside
//! them are accepted, and `info` describes the simulated device.

mod common;

use common::{helmsman, text, Sim};

#[test]
fn set_refuses_a_tenth_over_each_limit_and_accepts_a_tenth_under() {
    let sim = Sim::serve(&[]);
    for (axis, over, under, limit) in [
        ("x", "30.1", "29.9", 30),
        ("y", "25.1", "24.9", 25),
        ("z", "15.1", "14.9", 15),
    ] {
        let flag = format!("--{axis}");
        let o = helmsman(&["set", "--port", &sim.port, &flag, over, "--for", "0.1 s"]);
        assert_eq!(o.status.code(), Some(2), "{axis} {over}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("{axis}-axis limit is {limit} mT")) && err.lines().count() == 1,
            "{axis} {over}: the refusal names the limit on one line: {err}"
        );
        let o = helmsman(&["set", "--port", &sim.port, &flag, under, "--for", "0.1 s"]);
        assert!(o.status.success(), "{axis} {under}: {}", text(&o));
    }
    // Nothing refused was applied and everything accepted ramped down.
    let o = helmsman(&["status", "--port", &sim.port, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let status: serde_json::Value = serde_json::from_slice(&o.stdout).expect("status JSON");
    assert_eq!(status["state"], "Idle", "{status}");
    sim.finish();
}

#[test]
fn info_describes_the_simulated_device() {
    let sim = Sim::serve(&[]);
    let o = helmsman(&["info", "--port", &sim.port, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).expect("info JSON");
    assert_eq!(
        info["protocol_version"],
        helmsman_protocol::PROTOCOL_VERSION
    );
    assert_eq!(info["firmware"], "helmsman-sim");
    for (axis, limit) in [("x", 30.0), ("y", 25.0), ("z", 15.0)] {
        assert_eq!(info["limits_mt"][axis], limit, "{info}");
    }
    sim.finish();
}
