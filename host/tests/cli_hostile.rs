//! The `helmsman` binary as a new and then a hostile user meets it: scripts
//! past the limits, flag values no one should type, wrong files as ports
//! and outputs, text with control characters. Nothing is cut short in
//! silence, nothing panics or hangs, and every refusal says what was wrong,
//! where, and which limit (with its sign) it broke.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::PtyDevice;

/// Runs `helmsman` with `args`, killing it if it takes longer than `limit`
/// (a hang is a failure, not a stuck test).
fn helmsman_within(args: &[&str], limit: Duration) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start helmsman");
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let guard = std::thread::spawn(move || {
        if rx.recv_timeout(limit).is_err() {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            return true;
        }
        false
    });
    let out = child.wait_with_output().expect("helmsman output");
    let _ = tx.send(());
    assert!(
        !guard.join().unwrap_or(false),
        "helmsman {args:?} did not finish within {limit:?}"
    );
    out
}

fn helmsman(args: &[&str]) -> Output {
    helmsman_within(args, Duration::from_secs(60))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A refusal: the exit code, and no panic on the way.
fn refused(o: &Output, code: i32) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// A fresh directory for one test, removed when the test ends.
struct Dir(PathBuf);

impl std::ops::Deref for Dir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn dir(name: &str) -> Dir {
    let d = std::env::temp_dir().join(format!("helmsman-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Dir(d)
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

/// `n` one-segment steps.
fn steps(n: usize) -> String {
    let mut s = String::new();
    for _ in 0..n {
        s.push_str("[[step]]\nduration = \"1 ms\"\ny = \"1 mT\"\n");
    }
    s
}

#[test]
fn a_script_past_max_segments_is_refused_by_check_preview_and_plot() {
    let d = dir("segments");
    let most = write(&d, "most.toml", &steps(4096));
    let o = helmsman(&["check", &most, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["segments"], 4096);

    let over = write(&d, "over.toml", &steps(4097));
    // Step 4097 starts on line 3 * 4096 + 1.
    let at = format!("over.toml:{}:1:", 3 * 4096 + 1);
    let png = d.join("over.png");
    for args in [
        vec!["check", over.as_str()],
        vec!["preview", over.as_str(), "--csv"],
        vec!["plot", over.as_str(), "-o", png.to_str().unwrap()],
    ] {
        let o = helmsman(&args);
        let e = refused(&o, 1);
        assert!(
            e.contains(&at) && e.contains("4097 segments") && e.contains("MAX_SEGMENTS = 4096"),
            "{args:?}: {e}"
        );
        assert!(stdout(&o).is_empty(), "{args:?}: nothing printed as valid");
    }
    assert!(!png.exists());

    // A block repeated past the limit is refused at its repeat, unexpanded.
    let text = "[blocks.b]\n[[blocks.b.segment]]\nduration = \"1 ms\"\n[[blocks.b.segment]]\nduration = \"1 ms\"\n[[step]]\nblock = \"b\"\nrepeat = 2049\n";
    let o = helmsman(&["check", &write(&d, "block.toml", text)]);
    let e = refused(&o, 1);
    assert!(
        e.contains("block.toml:8:10:") && e.contains("MAX_SEGMENTS"),
        "{e}"
    );
}

#[test]
fn a_byte_that_is_not_utf8_is_pointed_at_by_line_and_column() {
    let d = dir("latin1");
    let path = d.join("latin1.toml");
    // A comment saved in Latin-1: `é` as the single byte 0xe9.
    std::fs::write(
        &path,
        b"[[step]]\nduration = \"1 ms\"\n# caf\xe9\ny = \"1 mT\"\n",
    )
    .unwrap();
    let o = helmsman(&["check", path.to_str().unwrap()]);
    let e = refused(&o, 1);
    assert!(
        e.contains("latin1.toml:3:6:") && e.contains("not UTF-8 text (byte 32 is not)"),
        "{e}"
    );
}

#[test]
fn a_file_far_larger_than_any_script_is_refused_unread() {
    let d = dir("large");
    let mut text = steps(1);
    text.push_str(&"# padding\n".repeat((2 << 20) / 10 + 1));
    let big = write(&d, "big.toml", &text);
    let o = helmsman(&["check", &big]);
    let e = refused(&o, 1);
    assert!(e.contains("larger than 2 MiB"), "{e}");
    assert!(e.contains("MAX_SCRIPT_BYTES"), "{e}");
    // A file with no end is refused as well: it is not read to its end
    // (the guard kills a run that would hang reading it).
    let o = helmsman_within(&["check", "/dev/zero"], Duration::from_secs(60));
    let e = refused(&o, 1);
    assert!(
        e.contains("/dev/zero:1:1:") && e.contains("larger than 2 MiB"),
        "{e}"
    );

    // As many steps as fit: every one is still checked, each in its turn
    // (not rescanning the text from its start for each).
    let step = "[[step]]\nduration=\"1ms\"\n";
    let n = (2 << 20) / step.len();
    let many = write(&d, "many.toml", &step.repeat(n));
    let o = helmsman_within(&["check", &many], Duration::from_secs(30));
    let e = refused(&o, 1);
    assert!(e.contains(&format!("many.toml:{}:1:", 2 * 4096 + 1)), "{e}");
    let bad = write(&d, "bad.toml", &step.replace("1ms", "1").repeat(n));
    let o = helmsman_within(&["check", &bad], Duration::from_secs(30));
    let e = refused(&o, 1);
    assert_eq!(e.lines().filter(|l| l.contains("no unit")).count(), n);
}

#[test]
fn hold_times_no_duration_can_hold_are_refused_without_a_panic() {
    // No device is needed: the value is refused before the port is opened.
    for (value, says) in [
        ("-1s", "longer than 0 s"),
        ("1e30 s", "longer than the longest hold"),
        ("0 s", "longer than 0 s"),
        ("NaN s", "expected a time"),
        ("1e400 s", "not a finite value"),
    ] {
        let o = helmsman(&[
            "set",
            "--port",
            "/dev/helmsman-none",
            "--x",
            "1",
            &format!("--for={value}"),
        ]);
        let e = refused(&o, 1);
        assert!(e.contains(says) && e.contains("--for"), "{value}: {e}");
    }
}

#[test]
fn preview_tick_rates_outside_the_range_are_refused_at_once() {
    let d = dir("tick");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.01 s\"\ny = \"5 mT\"\n",
    );
    for tick in ["4294967295", "0", "-1", "10.5"] {
        let o = helmsman_within(
            &["preview", &s, "--csv", "--tick-hz", tick],
            Duration::from_secs(20),
        );
        let e = refused(&o, 1);
        assert!(
            e.contains("--tick-hz") && e.contains("between 1 and 1000000 Hz"),
            "{tick}: {e}"
        );
    }
    let o = helmsman(&["preview", &s, "--csv", "--tick-hz", "1000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // 10 ms at 1 kHz, plus the ramp-down.
    assert!(stdout(&o).lines().count() > 10);
    for rate in ["0", "-5", "NaN", "inf"] {
        let o = helmsman(&["preview", &s, "--csv", "--rate", rate]);
        let e = refused(&o, 1);
        assert!(
            e.contains("--rate") && e.contains("positive"),
            "{rate}: {e}"
        );
    }
}

#[test]
fn set_refusals_keep_the_sign_and_units_are_accepted() {
    let dev = PtyDevice::start();
    let port = dev.path.as_str();
    let o = helmsman(&["set", "--port", port, "--y", "-25.1"]);
    let e = refused(&o, 2);
    assert!(
        e.contains("-25.1 mT requested") && e.contains("y-axis limit is 25 mT"),
        "{e}"
    );
    let o = helmsman(&["set", "--port", port, "--z", "-0.0151 T"]);
    let e = refused(&o, 2);
    assert!(e.contains("-15.1 mT requested"), "{e}");

    let o = helmsman(&["set", "--port", port, "--x", "NaN"]);
    let e = refused(&o, 1);
    assert!(
        e.contains("not a finite field") && !e.contains("amplitude"),
        "{e}"
    );

    let o = helmsman(&[
        "set", "--port", port, "--x", "10 mT", "--y", "-2 mT", "--for", "50 ms",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holding x 10 mT, y -2 mT, z 0 mT"),
        "{}",
        stderr(&o)
    );
    let o = helmsman(&["set", "--port", port, "--x", "10 s"]);
    let e = refused(&o, 1);
    assert!(e.contains("unknown unit \"s\""), "{e}");
}

#[test]
fn files_that_are_not_serial_ports_are_named_as_such() {
    let d = dir("ports");
    let file = write(&d, "notes.txt", "not a port\n");
    for (port, what) in [
        (file.as_str(), "a regular file"),
        ("/dev/null", "not a terminal"),
        (d.to_str().unwrap(), "a directory"),
    ] {
        let o = helmsman(&["info", "--port", port]);
        let e = refused(&o, 3);
        assert!(
            e.contains("is not a serial port") && e.contains(what) && !e.contains("typewriter"),
            "{port}: {e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

#[test]
fn plot_outputs_are_checked_before_any_work_and_named_plainly() {
    let d = dir("plot");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.1 s\"\ny = \"5 mT\"\n",
    );
    let o = helmsman(&["plot", &s, "-o", "/helmsman-missing/x.png"]);
    let e = refused(&o, 1);
    assert!(
        e.contains("/helmsman-missing") && e.contains("does not exist") && !e.contains("Error("),
        "{e}"
    );
    let o = helmsman(&["plot", &s, "-o", d.join("x.jpg").to_str().unwrap()]);
    let e = refused(&o, 1);
    assert!(e.contains("use a .svg or .png"), "{e}");
    let png = d.join("x.png");
    let o = helmsman(&["plot", &s, "-o", png.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn a_ramp_longer_than_its_segment_reports_the_peak_it_reaches() {
    let d = dir("over");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"1 s\"\ny = { from = \"0 mT\", to = \"20 mT\", over = \"2 s\" }\n",
    );
    let o = helmsman(&["check", &s, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let peak = v["peak_mt"]["y"].as_f64().unwrap();
    assert!((peak - 10.0).abs() < 1e-3, "{v}");
    // What the device plays agrees.
    let o = helmsman(&["preview", &s, "--csv"]);
    let most = stdout(&o)
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2)?.parse::<f64>().ok())
        .fold(0.0f64, f64::max);
    assert!((most - peak).abs() < 0.01, "preview {most}, check {peak}");
}

#[test]
fn type_errors_do_not_hide_the_other_problems() {
    let d = dir("types");
    let text = "[[step]]\nduration = 1\ny = \"2 Hz\"\n[[step]]\nduration = \"1 s\"\nrepeat = 2.5\nx = 24\n[[step]]\nduration = \"1 s\"\nz = \"15.1 mT\"\n";
    let o = helmsman(&["check", &write(&d, "t.toml", text)]);
    let e = refused(&o, 1);
    let lines: Vec<&str> = e.lines().collect();
    assert_eq!(lines.len(), 5, "{e}");
    for (i, (at, says)) in [
        ("t.toml:2:12:", "no unit"),
        ("t.toml:3:5:", "unknown unit \"Hz\""),
        ("t.toml:6:10:", "repeat must be a plain whole number"),
        ("t.toml:7:5:", "no unit"),
        ("t.toml:10:5:", "FIELD_LIMIT_MT[z]"),
    ]
    .iter()
    .enumerate()
    {
        assert!(
            lines[i].contains(at) && lines[i].contains(says),
            "line {i}: {e}"
        );
    }
}

#[test]
fn control_characters_from_a_script_are_escaped() {
    let d = dir("controls");
    // TOML's own escapes put the control characters into the values.
    let text = "name = \"\\u001b[2Jgone\"\n[[step]]\nlabel = \"\\u0007\"\nduration = \"1 s\"\ny = \"5 \\u001b[31mmT\"\n";
    let s = write(&d, "c.toml", text);
    let o = helmsman(&["check", &s]);
    let e = refused(&o, 1);
    assert!(!e.contains('\u{1b}'), "{e:?}");
    assert!(e.contains("\\u{1b}[31mmT"), "{e}");
    let ok = write(&d, "ok.toml", &text.replace("5 \\u001b[31mmT", "5 mT"));
    let o = helmsman(&["check", &ok]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        !out.contains('\u{1b}') && out.contains("\\u{1b}[2Jgone"),
        "{out:?}"
    );
    let o = helmsman(&["set", "--port", "/dev/null", "--x", "1 \u{1b}[2J"]);
    let e = refused(&o, 1);
    assert!(!e.contains('\u{1b}'), "{e:?}");
}

#[test]
fn a_recording_is_not_overwritten_without_force_and_outputs_are_checked_first() {
    let dev = PtyDevice::start();
    let d = dir("record");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.2 s\"\ny = \"5 mT\"\n",
    );
    let record = write(&d, "t.csv", "precious\n");
    let o = helmsman(&["run", &s, "--port", &dev.path, "--record", &record]);
    let e = refused(&o, 1);
    assert!(e.contains("already exists") && e.contains("--force"), "{e}");
    assert_eq!(std::fs::read_to_string(&record).unwrap(), "precious\n");

    // Bad output names cost nothing: refused before the port is opened.
    let long = write(
        &d,
        "long.toml",
        "[[step]]\nduration = \"30 s\"\ny = \"5 mT\"\n",
    );
    let fresh = d.join("fresh.csv");
    for (flag, value, says) in [
        ("--plot", d.join("p.jpg"), "use a .svg or .png"),
        (
            "--plot",
            PathBuf::from("/helmsman-missing/p.svg"),
            "does not exist",
        ),
        (
            "--record",
            PathBuf::from("/helmsman-missing/t.csv"),
            "does not exist",
        ),
        ("--record", d.to_path_buf(), "is a directory"),
    ] {
        let mut args = vec![
            "run",
            &long,
            "--port",
            &dev.path,
            flag,
            value.to_str().unwrap(),
        ];
        if flag == "--plot" {
            args.extend(["--record", fresh.to_str().unwrap()]);
        }
        let o = helmsman(&args);
        let e = refused(&o, 1);
        assert!(
            e.contains(flag) && e.contains(says),
            "{flag} {value:?}: {e}"
        );
        assert_eq!(
            dev.bytes_received(),
            0,
            "{flag} {value:?}: refused only after talking to the device"
        );
        assert!(!e.contains("free space"), "{e}");
        assert!(!fresh.exists());
    }

    let o = helmsman(&[
        "run", &s, "--port", &dev.path, "--record", &record, "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The count above would have seen a command that talked to the device.
    assert!(dev.bytes_received() > 0);
    let csv = std::fs::read_to_string(&record).unwrap();
    assert!(csv.starts_with("# helmsman telemetry recording\n"), "{csv}");
    assert!(
        csv.lines().any(|l| l.starts_with("t_s,tick,state")),
        "{csv}"
    );
    assert!(csv.lines().count() > 10, "{csv}");
}

#[test]
fn a_recording_that_cannot_be_written_is_an_error_that_says_where_the_samples_are() {
    let dev = PtyDevice::start();
    let d = dir("record-full");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.2 s\"\ny = \"5 mT\"\n",
    );
    // A full disk, found when the recording is flushed at the end.
    let o = helmsman(&["run", &s, "--port", &dev.path, "--record", "/dev/full"]);
    let e = refused(&o, 1);
    assert!(
        e.contains("cannot write the telemetry to /dev/full") && e.contains("free space"),
        "{e}"
    );
    assert!(!e.contains("in the plot"), "no plot was asked for: {e}");
    assert!(e.contains("no --plot keeps them"), "{e}");

    let plot = d.join("p.svg");
    let o = helmsman(&[
        "run",
        &s,
        "--port",
        &dev.path,
        "--record",
        "/dev/full",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    let e = refused(&o, 1);
    assert!(e.contains("are in the plot and the summary"), "{e}");
    assert!(plot.exists());
}

#[test]
fn preview_names_the_file_it_cannot_write_and_refuses_a_rate_above_the_tick() {
    let d = dir("preview-out");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.2 s\"\ny = \"5 mT\"\n",
    );
    let o = helmsman(&["preview", &s, "--csv", "-o", "/proc/helmsman-no.csv"]);
    let e = refused(&o, 1);
    assert!(
        e.contains("cannot write the preview to /proc/helmsman-no.csv"),
        "{e}"
    );

    let out = d.join("p.csv");
    for (args, tick) in [
        (vec!["--rate", "1e6"], "10000 Hz"),
        (vec!["--rate", "101", "--tick-hz", "100"], "100 Hz"),
    ] {
        let mut all = vec!["preview", &s, "--csv", "-o", out.to_str().unwrap()];
        all.extend(args);
        let o = helmsman(&all);
        let e = refused(&o, 1);
        assert!(
            e.contains("--rate") && e.contains(&format!("at most {tick}")),
            "{e}"
        );
        assert!(!out.exists(), "a refused preview wrote {out:?}");
    }
    // The tick rate itself is every tick.
    let o = helmsman(&["preview", &s, "--csv", "--rate", "10000"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let every = helmsman(&["preview", &s, "--csv"]);
    assert_eq!(stdout(&o), stdout(&every));
}

#[test]
fn an_empty_port_is_a_usage_error_naming_the_flag() {
    let d = dir("empty-port");
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"0.2 s\"\ny = \"5 mT\"\n",
    );
    for args in [
        vec!["status", "--port", ""],
        vec!["set", "--port", " ", "--x", "1"],
        vec!["check", &s, "--port", ""],
    ] {
        let o = helmsman(&args);
        let e = refused(&o, 1);
        assert!(e.contains("'--port <PORT>'") && e.contains("empty"), "{e}");
    }
}

#[test]
fn a_preview_is_written_as_it_is_computed_and_stops_with_its_reader() {
    use std::io::BufRead as _;
    let d = dir("stream");
    // 10 000 hours of ticks: no preview of it could be computed first.
    let s = write(
        &d,
        "s.toml",
        "[[step]]\nduration = \"60 min\"\nrepeat = 10000\ny = { sine = \"5 mT\", frequency = \"1 Hz\" }\n",
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["preview", &s, "--csv"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start helmsman");
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = std::io::BufReader::new(stdout).lines();
        let header = lines.next().and_then(Result::ok);
        let rows = (0..1000).filter(|_| lines.next().is_some()).count();
        // The reader goes away, as `| head` does.
        drop(lines);
        let _ = tx.send((header, rows));
    });
    let Ok((header, rows)) = rx.recv_timeout(Duration::from_secs(20)) else {
        let _ = child.kill();
        let _ = child.wait();
        panic!("no rows within 20 s: the preview is computed before it is written");
    };
    assert_eq!(header.as_deref(), Some("t_s,bx_mt,by_mt,bz_mt"));
    assert_eq!(rows, 1000);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("preview went on after its reader left");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
}

#[test]
fn no_output_overwrites_the_script_it_is_made_from() {
    let dev = PtyDevice::start();
    let d = dir("self");
    let text = "[[step]]\nduration = \"0.2 s\"\ny = \"5 mT\"\n";
    let s = write(&d, "s.toml", text);
    // The same file under another name: relative to its directory, and
    // through a hard link.
    let link = d.join("same.csv");
    std::fs::hard_link(&s, &link).unwrap();
    let link = link.to_str().unwrap().to_owned();
    let dotted = d.join(".").join("s.toml");
    let dotted = dotted.to_str().unwrap().to_owned();
    let svg = d.join("s.svg");
    std::fs::hard_link(&s, &svg).unwrap();
    let svg = svg.to_str().unwrap().to_owned();
    for args in [
        vec!["preview", &s, "--csv", "-o", &dotted],
        vec!["preview", &s, "--csv", "-o", &link],
        vec!["plot", &s, "-o", &svg],
        vec!["run", &s, "--port", &dev.path, "--record", &link, "--force"],
        vec!["run", &s, "--port", &dev.path, "--plot", &svg],
    ] {
        let o = helmsman(&args);
        let e = refused(&o, 1);
        assert!(e.contains("which this command reads"), "{args:?}: {e}");
        assert_eq!(std::fs::read_to_string(&s).unwrap(), text, "{args:?}");
    }
    assert_eq!(
        dev.bytes_received(),
        0,
        "refused only after talking to the device"
    );
    // Another file is still written.
    let other = d.join("other.csv");
    let o = helmsman(&["preview", &s, "--csv", "-o", other.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&other).unwrap().starts_with("t_s,"));
    // Written beside itself and renamed: nothing else is left.
    assert!(!d.join("other.csv.partial").exists());
}

#[test]
fn a_plot_too_long_to_step_through_is_refused_at_once() {
    let d = dir("long-plot");
    // Ten thousand hours of a hold: check skips it, a plot would step
    // through every tick for hours.
    let s = write(
        &d,
        "long.toml",
        "[[step]]\nduration = \"60 min\"\nrepeat = 10000\ny = \"5 mT\"\n",
    );
    let out = d.join("x.png");
    let o = helmsman_within(
        &["plot", &s, "-o", out.to_str().unwrap()],
        Duration::from_secs(20),
    );
    let e = refused(&o, 1);
    assert!(
        e.contains("the program lasts 10000.0 h") && e.contains("helmsman check"),
        "{e}"
    );
    assert!(!out.exists());
    let o = helmsman_within(&["check", &s], Duration::from_secs(20));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_name_of_a_megabyte_is_shown_clipped_and_kept_whole_in_json() {
    let d = dir("long-name");
    let name = "n".repeat(1_000_000);
    let s = write(
        &d,
        "s.toml",
        &format!("name = \"{name}\"\n[[step]]\nduration = \"1 s\"\ny = \"1 mT\"\n"),
    );
    let o = helmsman(&["check", &s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.len() < 2000, "{} bytes printed", out.len());
    assert!(out.contains("(1000000 characters;"), "{out}");
    let o = helmsman(&["check", &s, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["name"].as_str().map(str::len), Some(1_000_000));
}
