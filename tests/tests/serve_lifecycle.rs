//! `hil-sim serve` as an instrument: it serves whatever its standard input
//! is (a service manager, `nohup` and `&` in a script all give it one that
//! is closed or empty), stops on SIGTERM, after `--for`, and at the end of
//! its standard input only when asked to (`--stdin-stop`); `hil-sim scenes`
//! lists what `--scene` takes.

mod common;

use std::io::{BufRead as _, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::binary;

/// Starts `hil-sim serve ARGS` with standard input from `stdin` and waits
/// for the line naming its port.
fn serve(args: &[&str], stdin: Stdio) -> (Child, String) {
    let mut child = Command::new(binary("hil-sim"))
        .arg("serve")
        .args(args)
        .stdin(stdin)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start hil-sim");
    let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
    let mut port = None;
    let mut stops = None;
    for line in lines.by_ref() {
        let line = line.expect("read hil-sim output");
        if let Some(p) = line.strip_prefix("serial: ") {
            port = Some(p.trim().to_string());
        }
        if let Some(s) = line.strip_prefix("stops: ") {
            stops = Some(s.to_string());
            break;
        }
    }
    assert!(stops.is_some(), "serve says how it stops");
    // Keep reading its output so that it never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    (child, port.expect("serve printed its port"))
}

/// Waits up to `limit` for `child` to exit; its exit status if it did.
fn exited_within(child: &mut Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().expect("try_wait") {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

#[test]
fn serve_keeps_serving_with_its_standard_input_at_its_end() {
    let (mut child, port) = serve(&[], Stdio::null());
    assert!(std::path::Path::new(&port).exists(), "{port}");
    assert!(
        exited_within(&mut child, Duration::from_secs(1)).is_none(),
        "serve ended although only its standard input did"
    );
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let status = exited_within(&mut child, Duration::from_secs(10)).expect("SIGTERM stops it");
    assert!(status.success(), "{status:?}");
}

#[test]
fn serve_stops_after_for_and_at_the_end_of_input_when_asked() {
    let (mut child, _) = serve(&["--for", "0.5"], Stdio::null());
    let status = exited_within(&mut child, Duration::from_secs(10)).expect("--for stops it");
    assert!(status.success(), "{status:?}");

    let (mut child, _) = serve(&["--stdin-stop"], Stdio::piped());
    assert!(exited_within(&mut child, Duration::from_millis(500)).is_none());
    drop(child.stdin.take());
    let status = exited_within(&mut child, Duration::from_secs(10)).expect("end of input stops it");
    assert!(status.success(), "{status:?}");

    for bad in ["0", "-1", "nan", "1e30", "soon"] {
        let o = Command::new(binary("hil-sim"))
            .args(["serve", "--for", bad])
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains("--for"),
            "--for {bad}: {err}"
        );
    }
}

#[test]
fn scenes_lists_every_built_in_scene_with_its_description() {
    let o = Command::new(binary("hil-sim"))
        .args(["scenes", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let list: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for want in [
        "coil-only",
        "switching",
        "crawl",
        "rotate",
        "l-path",
        "swim",
        "push",
        "stent",
        "logic",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    assert!(list
        .as_array()
        .unwrap()
        .iter()
        .all(|e| !e["description"].as_str().unwrap().is_empty()));
    let text = Command::new(binary("hil-sim"))
        .arg("scenes")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&text.stdout).contains("l-path"));
}
