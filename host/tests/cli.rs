//! The `helmsman` binary: exit codes, one-line errors, and commands over a
//! real pseudo-terminal to the firmware device core.

mod support;

use std::process::{Command, Output};

use support::PtyDevice;

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(args)
        .output()
        .expect("run helmsman")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn examples() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples")
}

#[test]
fn check_accepts_every_example_and_refuses_a_bad_script_with_its_position() {
    // The gait scripts of the demonstrations; `examples/templates/` holds
    // sweep templates, which are scripts only once their placeholders are
    // filled in.
    for entry in std::fs::read_dir(examples()).unwrap() {
        let path = entry.unwrap().path();
        if !path.is_file() {
            continue;
        }
        let o = helmsman(&["check", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["valid"], true);
        assert!(v["duration_s"].as_f64().unwrap() > 0.0);
    }
    let dir = std::env::temp_dir().join(format!("helmsman-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[[step]]\nduration = \"1 s\"\nz = \"15.1 mT\"\n").unwrap();
    let o = helmsman(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("bad.toml:3:5:"), "{e}");
    assert!(e.contains("FIELD_LIMIT_MT[z] = 15 mT"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn preview_prints_one_row_per_sampled_tick() {
    let script = examples().join("push.toml");
    let o = helmsman(&[
        "preview",
        script.to_str().unwrap(),
        "--csv",
        "--rate",
        "100",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_s,bx_mt,by_mt,bz_mt"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // 4.5 s at 100 Hz, plus the ramp-down's last tick.
    assert!((450..=460).contains(&rows.len()), "{}", rows.len());
    let peak = rows.iter().fold(0.0f64, |m, r| m.max(r[2]));
    assert_eq!(peak, 24.0);
    assert_eq!(rows.last().unwrap()[1..], [0.0, 0.0, 0.0]);
}

#[test]
fn a_missing_port_is_a_link_failure_with_advice() {
    let o = helmsman(&["info", "--port", "/dev/helmsman-no-such-port"]);
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(
        e.contains("no serial port") && e.contains("helmsman ports"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn set_over_a_pty_refuses_just_over_each_limit_and_accepts_just_under() {
    let dev = PtyDevice::start();
    let port = dev.path.as_str();
    for (flag, over, under, limit) in [
        ("--x", "30.1", "29.9", "FIELD_LIMIT_MT[x] = 30 mT"),
        ("--y", "25.1", "24.9", "FIELD_LIMIT_MT[y] = 25 mT"),
        ("--z", "15.1", "14.9", "FIELD_LIMIT_MT[z] = 15 mT"),
    ] {
        let o = helmsman(&["set", "--port", port, flag, over]);
        assert_eq!(o.status.code(), Some(2), "{flag} {over}: {}", stderr(&o));
        assert!(stderr(&o).contains(limit), "{}", stderr(&o));
        let o = helmsman(&["set", "--port", port, flag, under, "--for", "50 ms"]);
        assert!(o.status.success(), "{flag} {under}: {}", stderr(&o));
    }
    let o = helmsman(&["info", "--port", port, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["protocol_version"], helmsman_protocol::PROTOCOL_VERSION);
    assert_eq!(v["firmware"], "helmsman-test");
    assert_eq!(v["limits_mt"]["y"], 25.0);
}

#[test]
fn a_busy_port_is_refused_at_once() {
    let dev = PtyDevice::start();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let _held = rt
        .block_on(async { helmsman_host::serial::open(&dev.path, 115_200) })
        .unwrap();
    let o = helmsman(&["status", "--port", &dev.path]);
    assert_eq!(o.status.code(), Some(3));
    assert!(stderr(&o).contains("in use"), "{}", stderr(&o));
}

#[test]
fn a_helmsman_whose_control_socket_comes_up_late_is_not_taken_for_another_program() {
    use std::os::unix::fs::DirBuilderExt;
    let dev = PtyDevice::start();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let _held = rt
        .block_on(async { helmsman_host::serial::open(&dev.path, 115_200) })
        .unwrap();
    // As a helmsman that has just locked the port: its socket opens only
    // once its device has answered, a moment after the lock.
    let child = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["status", "--port", &dev.path])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start helmsman");
    std::thread::sleep(std::time::Duration::from_millis(400));
    let socket = helmsman_host::control::socket_path(&dev.path);
    let dir = socket.parent().unwrap();
    let _ = std::fs::DirBuilder::new().mode(0o700).create(dir);
    let listener = std::os::unix::net::UnixListener::bind(&socket).expect("bind the socket");
    let o = child.wait_with_output().unwrap();
    drop(listener);
    let _ = std::fs::remove_file(&socket);
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(e.contains("held by another helmsman"), "{e}");
    assert!(!e.contains("no helmsman"), "{e}");
}

#[test]
fn run_over_a_pty_records_the_previewed_setpoints() {
    let dev = PtyDevice::start();
    let dir = std::env::temp_dir().join(format!("helmsman-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("short.toml");
    std::fs::write(
        &script,
        "[[step]]\nduration = \"0.4 s\"\nx = { from = \"0 mT\", to = \"-20 mT\" }\n[[step]]\nduration = \"0.2 s\"\ny = \"10 mT\"\n",
    )
    .unwrap();
    let record = dir.join("telemetry.csv");
    let plot = dir.join("fields.svg");
    let o = helmsman(&[
        "run",
        script.to_str().unwrap(),
        "--port",
        &dev.path,
        "--record",
        record.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000);
    let recorded = std::fs::read_to_string(&record).unwrap();
    let preview = helmsman_host::preview::preview(
        &helmsman_host::gait::parse_file(&script).unwrap(),
        support::config(),
        None,
    )
    .unwrap();
    // The comment lines: what the recording is of and with.
    let program = helmsman_host::gait::parse_file(&script).unwrap();
    let comments: Vec<&str> = recorded
        .lines()
        .take_while(|l| l.starts_with('#'))
        .collect();
    assert_eq!(comments[0], "# helmsman telemetry recording", "{recorded}");
    assert_eq!(comments[1], format!("# script: {}", script.display()));
    assert_eq!(
        comments[2],
        format!("# checksum: 0x{:08x}", program.checksum())
    );
    assert_eq!(comments[3], "# firmware: helmsman-test 0.1.0");
    assert_eq!(
        comments[4],
        format!("# protocol: {}", helmsman_protocol::PROTOCOL_VERSION)
    );
    // The test device's coils are the reference pair, 2 mT/A on each axis.
    assert_eq!(comments[5], "# coil constants: 2,2,2 mT/A (x,y,z)");
    let started = comments[6].strip_prefix("# started: ").unwrap();
    assert!(
        started.len() == 20 && started.ends_with('Z') && &started[10..11] == "T",
        "{started}"
    );
    let mut lines = recorded.lines().skip(comments.len());
    assert_eq!(
        lines.next(),
        Some("t_s,tick,state,segment,bx_mt,by_mt,bz_mt,ix_a,iy_a,iz_a")
    );
    let mut compared = 0;
    for line in lines {
        let cols: Vec<&str> = line.split(',').collect();
        // Each field and current in its shortest form as an f32: it reads
        // back to an f32 that prints the same (no 0.049999997 for a value
        // written as 0.05 and no f64 digits of an f32).
        for v in &cols[4..10] {
            assert_eq!(v.parse::<f32>().unwrap().to_string(), *v, "{line}");
        }
        let t: f64 = cols[0].parse().unwrap();
        let k = (t * support::TICK_HZ as f64).round();
        let b: Vec<f32> = cols[4..7].iter().map(|v| v.parse().unwrap()).collect();
        if k >= 0.0 && (k as usize) < preview.len() {
            assert_eq!(b, preview[k as usize].setpoint_mt, "t = {t}");
            compared += 1;
        }
    }
    assert!(compared >= 50, "{compared}");
    std::fs::remove_dir_all(&dir).unwrap();
}
