//! The `helmsman` command when the world misbehaves: a port another
//! process holds, a port that vanishes and comes back under another name, a
//! device of another protocol version, a half-written script, and a full
//! disk under the telemetry recording. Each gets its exit code and one
//! clear line; nothing is lost that could be kept.

mod common;

use std::io::{Read, Write};
use std::process::{Command, Stdio};

use common::{binary, helmsman, out_dir, run_args, text, Sim};
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::{DeviceMessage, HostMessage, NackReason, MAX_FRAME_LEN};

#[test]
fn a_second_process_on_the_same_port_is_told_it_is_busy() {
    let sim = Sim::serve(&[]);
    let mut holder = Command::new(binary("helmsman"))
        .args(["set", "--port", &sim.port, "--x", "1", "--for", "3 s"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start helmsman set");
    // Wait until the holder has the port: it says so once its field is on.
    let stderr = holder.stderr.take().expect("stderr");
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stderr));
    let said = lines.next().and_then(Result::ok).unwrap_or_default();
    assert!(said.starts_with("holding"), "the holder said {said:?}");
    // `info` is not forwarded by the holder (`status`, `stop`, `estop`
    // and `monitor` are: tests/cli_control.rs).
    let second = helmsman(&["info", "--port", &sim.port]);
    let _ = holder.kill();
    let _ = holder.wait();
    assert_eq!(second.status.code(), Some(3), "{}", text(&second));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(
        err.contains("held by another helmsman") && err.contains("helmsman stop"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn a_port_that_vanishes_and_returns_under_another_name() {
    let first = Sim::serve(&[]);
    let old = first.port.clone();
    let o = helmsman(&["status", "--port", &old]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    first.finish();
    // Back, as a replugged adapter often is, under a new name; keep the
    // old name unused by holding the new one first.
    let second = Sim::serve(&[]);
    if second.port != old {
        let gone = helmsman(&["status", "--port", &old]);
        assert_eq!(gone.status.code(), Some(3), "{}", text(&gone));
        let err = String::from_utf8_lossy(&gone.stderr);
        assert!(err.contains(&old), "{err}");
    }
    let o = helmsman(&["status", "--port", &second.port]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
}

#[test]
fn a_device_of_another_protocol_version_is_named() {
    // A device that speaks only the next version: every frame it gets is
    // answered with a frame of that version saying so.
    let other = helmsman_protocol::PROTOCOL_VERSION + 1;
    let pty = nix::pty::openpty(None, None).expect("openpty");
    let path = nix::unistd::ttyname(&pty.slave).expect("ttyname");
    let mut t = nix::sys::termios::tcgetattr(&pty.slave).expect("tcgetattr");
    nix::sys::termios::cfmakeraw(&mut t);
    nix::sys::termios::tcsetattr(&pty.slave, nix::sys::termios::SetArg::TCSANOW, &t)
        .expect("tcsetattr");
    let master = std::fs::File::from(pty.master);
    let mut reader = master.try_clone().expect("clone");
    let mut writer = master;
    let _slave = pty.slave;
    std::thread::spawn(move || {
        let mut d = Decoder::new();
        let mut buf = [0u8; 256];
        while let Ok(n @ 1..) = reader.read(&mut buf) {
            for &b in &buf[..n] {
                let seq = match d.push::<HostMessage>(b) {
                    Some(Ok(f)) => f.seq,
                    Some(Err(e)) => match e.seq() {
                        Some(s) => s,
                        None => continue,
                    },
                    None => continue,
                };
                let mut wire = [0u8; MAX_FRAME_LEN];
                let reply = DeviceMessage::Nack(NackReason::VersionMismatch { device: other });
                if let Ok(n) = frame::encode_versioned(other, seq, &reply, &mut wire) {
                    let _ = writer.write_all(&wire[..n]);
                }
            }
        }
    });
    let o = helmsman(&["info", "--port", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("version {other}")), "{err}");
}

#[test]
fn a_half_written_script_is_refused_at_its_line_and_column() {
    let dir = out_dir("half-written");
    let path = dir.join("half.toml");
    let full = std::fs::read_to_string(common::repo().join("examples/crawl.toml")).unwrap();
    // The file as an editor that crashed mid-save leaves it.
    let cut = full.char_indices().nth(full.len() * 2 / 3).unwrap().0;
    let cut = full[..cut]
        .rfind('"')
        .map_or(cut, |q| q + 3)
        .min(full.len());
    std::fs::write(&path, &full[..cut]).unwrap();
    let o = helmsman(&["check", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let name = path.display().to_string();
    let at = err.find(&name).unwrap_or_else(|| panic!("{err}"));
    let mut parts = err[at + name.len()..].split(':').skip(1);
    let line: usize = parts.next().unwrap_or("").parse().unwrap_or(0);
    let column: usize = parts.next().unwrap_or("").parse().unwrap_or(0);
    assert!(line >= 1 && column >= 1, "no file:line:column in {err}");
}

#[test]
fn a_full_disk_under_the_recording_is_reported_and_the_rest_kept() {
    let dir = out_dir("full-disk");
    let script = dir.join("short.toml");
    std::fs::write(&script, "[[step]]\nduration = \"0.3 s\"\ny = \"5 mT\"\n").unwrap();
    let plot = dir.join("fields.svg");
    let sim = Sim::serve(&[]);
    let mut args = run_args(&script, &sim.port, "/dev/full", Some(&plot));
    args.push("--json");
    let o = helmsman(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("/dev/full") && err.contains("No space left"),
        "{err}"
    );
    // The run finished, and what it recorded is kept where it can be: the
    // plot of every sample and the summary naming how many there were.
    let summary: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    assert_eq!(summary["outcome"], "completed", "{summary}");
    assert!(summary["samples"].as_u64().unwrap_or(0) >= 20, "{summary}");
    let svg = std::fs::read_to_string(&plot).expect("the plot was written");
    assert!(svg.contains("<svg"), "{svg}");
}
