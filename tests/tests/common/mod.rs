//! Helpers of the end-to-end tests that drive the real binaries: the
//! `helmsman` CLI against `hil-sim serve` over a pseudo-terminal.

#![allow(dead_code)] // each test file uses a different part

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// A binary of the workspace, beside this test's profile directory
/// (`target/<profile>/deps/<test>` -> `target/<profile>/<name>`), where
/// `cargo build --workspace --bins` puts it.
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let path = exe
        .parent()
        .and_then(Path::parent)
        .map(|p| p.join(name))
        .expect("target directory");
    assert!(
        path.exists(),
        "{} is missing: run `cargo build --workspace --bins` first (scripts/test does)",
        path.display()
    );
    path
}

/// A fresh, empty output directory for one test under `target/e2e/`.
pub fn out_dir(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let target = exe
        .ancestors()
        .nth(3)
        .expect("target directory")
        .to_path_buf();
    let dir = target.join("e2e").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create output directory");
    dir
}

/// A running `hil-sim serve`.
pub struct Sim {
    child: Child,
    stdin: Option<ChildStdin>,
    /// The pseudo-terminal it serves on (`tcp://ADDR` with `--tcp`).
    pub port: String,
}

impl Sim {
    /// Starts `hil-sim serve` with these extra arguments and waits for the
    /// line that names its port.
    pub fn serve(args: &[&str]) -> Sim {
        let mut child = Command::new(binary("hil-sim"))
            .arg("serve")
            .arg("--stdin-stop")
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start hil-sim");
        let stdin = child.stdin.take();
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let port = loop {
            let line = lines
                .next()
                .expect("hil-sim printed its port")
                .expect("read hil-sim output");
            if let Some(p) = line.strip_prefix("serial: ") {
                break p.trim().to_string();
            }
            // With `--tcp ADDR`: the address, as `helmsman --port` takes it.
            if let Some(a) = line.strip_prefix("tcp: ") {
                break format!("tcp://{}", a.trim());
            }
        };
        // Keep draining its output so it never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        Sim { child, stdin, port }
    }

    /// Ends it the way a user does (end of its standard input) and waits;
    /// it writes its output files first.
    pub fn finish(mut self) {
        drop(self.stdin.take());
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(status) = self.child.try_wait().expect("wait for hil-sim") {
                assert!(status.success(), "hil-sim exited with {status}");
                return;
            }
            assert!(Instant::now() < deadline, "hil-sim did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        if self.stdin.is_some() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Runs `helmsman` with these arguments, with a generous time limit.
pub fn helmsman(args: &[&str]) -> Output {
    let child = Command::new(binary("helmsman"))
        .args(args)
        .current_dir(repo())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start helmsman");
    // Read its output while it runs (a large preview would otherwise fill
    // the pipe and never exit), and kill it if it hangs.
    let pid = child.id();
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    let watchdog = std::thread::spawn(move || {
        if done_rx.recv_timeout(Duration::from_secs(120)).is_err() {
            let _ = Command::new("kill").arg("-9").arg(pid.to_string()).status();
            return true;
        }
        false
    });
    let output = child.wait_with_output().expect("helmsman output");
    let _ = done_tx.send(());
    let killed = watchdog.join().unwrap_or(false);
    assert!(!killed, "helmsman {args:?} did not finish within 120 s");
    output
}

/// The text of a command's standard output and error, for messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A CSV file as a header and rows of fields.
pub struct Csv {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, as text fields.
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    /// Parses CSV text (no quoting: the project's files have none), after
    /// its `#` comment lines (a recording's header).
    pub fn parse(text: &str) -> Csv {
        let mut lines = text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
        let header = lines
            .next()
            .expect("CSV has a header")
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Csv { header, rows }
    }

    /// Reads a CSV file.
    pub fn read(path: &Path) -> Csv {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        Csv::parse(&text)
    }

    /// The index of a column.
    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// A column as numbers (empty fields as NaN).
    pub fn f64s(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| r.get(c).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN))
            .collect()
    }
}

/// A program far longer than any test waits for.
pub const LONG: &str = "[[step]]\nlabel = \"hold\"\nduration = \"30 s\"\ny = \"5 mT\"\n";

pub fn spawn(args: &[&str]) -> Child {
    Command::new(binary("helmsman"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start helmsman")
}

/// The arguments of `helmsman run SCRIPT --port PORT --record RECORD`,
/// with `--plot PLOT` if given: to pass on as they are, or to extend.
pub fn run_args<'a>(
    script: &'a Path,
    port: &'a str,
    record: &'a str,
    plot: Option<&'a Path>,
) -> Vec<&'a str> {
    let mut args = vec![
        "run",
        script.to_str().unwrap(),
        "--port",
        port,
        "--record",
        record,
    ];
    if let Some(plot) = plot {
        args.extend(["--plot", plot.to_str().unwrap()]);
    }
    args
}

/// Waits for `child` with a time limit (a command that hangs is a failure).
pub fn finish(child: Child, limit: Duration) -> Output {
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
        "helmsman did not end within {limit:?}"
    );
    out
}

/// Waits until `path` exists: the recording is created at the first sample.
pub fn wait_for(path: &Path) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !path.exists() {
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts a long `run` with a recording and a plot, and waits until it
/// plays.
pub fn long_run(dir: &Path, name: &str, port: &str) -> (Child, PathBuf, PathBuf) {
    let script = dir.join("long.toml");
    std::fs::write(&script, LONG).unwrap();
    let record = dir.join(format!("{name}.csv"));
    let plot = dir.join(format!("{name}.svg"));
    let child = spawn(&run_args(
        &script,
        port,
        record.to_str().unwrap(),
        Some(&plot),
    ));
    wait_for(&record);
    // Into the program, past its start.
    std::thread::sleep(Duration::from_millis(800));
    (child, record, plot)
}
