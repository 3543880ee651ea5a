//! Launchers of the backends the conformance suite runs against. Each one
//! starts a process that serves the protocol on a pty and yields that pty's
//! path; dropping it ends the process.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, Weak};
use std::thread;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};

use helmsman_protocol::Info;

use crate::client::Client;
use crate::paths;

/// The backends are real-time processes: the tests of one binary start them
/// one at a time, so that none of them is starved of the machine's cores.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Starts `B` (one backend at a time), connects a client with the version
/// handshake, and runs `check` on it; panics naming the backend, with its
/// output, if any of it fails.
pub fn with_connected<B: Backend>(check: impl FnOnce(Client, Info) -> Result<()>) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let backend = B::start().unwrap_or_else(|e| panic!("{}: cannot start: {e:#}", B::NAME));
    let result = Client::connect(backend.port()).and_then(|(client, info)| check(client, info));
    if let Err(e) = result {
        panic!(
            "{}: {e:#}\n--- backend output ---\n{}",
            B::NAME,
            backend.log()
        );
    }
}

/// How long a backend may take to name its pty.
const START_TIMEOUT: Duration = Duration::from_secs(20);

/// How long a backend process may live. No test needs it for more than a
/// minute or two; past this one is stuck, and killing the backend makes
/// every read of its pty (or its GDB socket) fail, so the stuck test ends
/// with an error and the backend's output instead of hanging the suite.
pub const LIFETIME: Duration = Duration::from_secs(300);

/// Something that serves the helmsman protocol on a serial port.
pub trait Backend: Sized {
    /// A short name for messages.
    const NAME: &'static str;

    /// Starts a fresh instance.
    fn start() -> Result<Self>;

    /// The path of the serial port it serves.
    fn port(&self) -> &str;

    /// What the process printed so far, for failure messages.
    fn log(&self) -> String;
}

/// A child process whose output is scanned for the pty it serves and kept.
struct Served {
    child: Arc<Mutex<Child>>,
    port: String,
    log: Arc<Mutex<String>>,
}

impl Served {
    /// Spawns `command` and waits for a line of its stdout or stderr that
    /// `find_port` turns into the port (a pty path or an address).
    fn spawn(
        mut command: Command,
        what: &str,
        find_port: fn(&str) -> Option<String>,
    ) -> Result<Self> {
        command.stdout(Stdio::piped()).stderr(Stdio::piped());
        let mut child = command
            .spawn()
            .with_context(|| format!("starting {what} ({command:?})"))?;
        let log = Arc::new(Mutex::new(String::new()));
        let (found, port_rx) = mpsc::channel();
        let stdout = child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>);
        let stderr = child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>);
        for stream in [stdout, stderr].into_iter().flatten() {
            let (log, found) = (Arc::clone(&log), found.clone());
            // Keep draining after the port is found, so that the child never
            // blocks on a full pipe.
            thread::spawn(move || {
                for line in BufReader::new(stream).lines() {
                    let Ok(line) = line else { break };
                    if let Some(port) = find_port(&line) {
                        let _ = found.send(port);
                    }
                    if let Ok(mut log) = log.lock() {
                        log.push_str(&line);
                        log.push('\n');
                    }
                }
            });
        }
        drop(found);
        match port_rx.recv_timeout(START_TIMEOUT) {
            Ok(port) => {
                let child = Arc::new(Mutex::new(child));
                kill_after(LIFETIME, Arc::downgrade(&child), Arc::clone(&log));
                Ok(Served { child, port, log })
            }
            Err(_) => {
                let _ = child.kill();
                let status = child.wait().ok();
                let log = log.lock().map(|l| l.clone()).unwrap_or_default();
                bail!("{what} named no pty within {START_TIMEOUT:?} (exit: {status:?}); it printed:\n{log}")
            }
        }
    }

    fn log(&self) -> String {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// The child's exit status if it has ended.
    fn try_wait(&self) -> Result<Option<ExitStatus>> {
        let mut child = self.child.lock().unwrap_or_else(|e| e.into_inner());
        Ok(child.try_wait()?)
    }
}

/// Kills the child after `limit` unless it was dropped before, and says so
/// in its log.
fn kill_after(limit: Duration, child: Weak<Mutex<Child>>, log: Arc<Mutex<String>>) {
    thread::spawn(move || {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if child.strong_count() == 0 {
                return;
            }
            thread::sleep(Duration::from_millis(200));
        }
        if let Some(child) = child.upgrade() {
            let mut child = child.lock().unwrap_or_else(|e| e.into_inner());
            if matches!(child.try_wait(), Ok(None)) {
                let _ = child.kill();
                if let Ok(mut log) = log.lock() {
                    log.push_str(&format!(
                        "[killed by the test suite: still running after {limit:?}]\n"
                    ));
                }
            }
        }
    });
}

impl Drop for Served {
    fn drop(&mut self) {
        let mut child = self.child.lock().unwrap_or_else(|e| e.into_inner());
        let _ = child.kill();
        let _ = child.wait();
    }
}

/// The QEMU firmware image booted in `qemu-system-arm` (LM3S6965 board)
/// with its UART0 on a pty.
pub struct Qemu {
    served: Served,
}

impl Qemu {
    /// Boots `image` (see [`paths::qemu_image`]).
    pub fn boot(image: &Path) -> Result<Self> {
        Self::boot_with(image, &[])
    }

    /// Boots `image` with `extra` arguments after those of [`qemu_args`]
    /// (a GDB stub, `-S` to wait for it before the first instruction).
    pub fn boot_with(image: &Path, extra: &[String]) -> Result<Self> {
        if !image.is_file() {
            bail!(
                "QEMU firmware image {} is missing: build it with scripts/build-firmware",
                image.display()
            );
        }
        let qemu = which("qemu-system-arm").context(
            "qemu-system-arm is not installed (Debian package qemu-system-arm); \
             the QEMU conformance tests cannot run without it",
        )?;
        let mut command = Command::new(qemu);
        command
            .args(qemu_args(image))
            .args(extra)
            .stdin(Stdio::null());
        let served = Served::spawn(command, "qemu-system-arm", qemu_pty)?;
        Ok(Qemu { served })
    }
}

impl Qemu {
    /// Waits up to `timeout` for QEMU to end: its exit status, or `None`
    /// if it still runs.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<Option<ExitStatus>> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(status) = self.served.try_wait()? {
                return Ok(Some(status));
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            thread::sleep(Duration::from_millis(20));
        }
    }
}

/// The arguments that boot `image` with the protocol on a pty.
///
/// `-icount shift=2` makes guest time count instructions (4 ns each), so
/// every 10 kHz tick has the same budget of 25 000 instructions whatever
/// the host's load; the core needs at most about 10 000 (soft float), so
/// the guest idles in every tick and QEMU serves the pty. With
/// `shift=auto` a loaded host shrinks the budget until the guest never
/// idles, input stops being delivered and the link watchdog trips. On a
/// busy host guest time runs slower than the wall clock, never faster;
/// the suite measures in device ticks. Semihosting lets a panicking image
/// end QEMU with a failure status.
pub fn qemu_args(image: &Path) -> Vec<String> {
    [
        "-cpu",
        "cortex-m3",
        "-machine",
        "lm3s6965evb",
        "-display",
        "none",
        "-monitor",
        "none",
        "-icount",
        "shift=2",
        "-semihosting-config",
        "enable=on,target=native",
        "-serial",
        "pty",
        "-kernel",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([image.display().to_string()])
    .collect()
}

/// Parses QEMU's `char device redirected to /dev/pts/N (label serial0)`.
pub fn qemu_pty(line: &str) -> Option<String> {
    let rest = line.split("char device redirected to ").nth(1)?;
    rest.split_whitespace().next().map(str::to_string)
}

impl Backend for Qemu {
    const NAME: &'static str = "qemu-lm3s6965";

    fn start() -> Result<Self> {
        Qemu::boot(&paths::qemu_image())
    }

    fn port(&self) -> &str {
        &self.served.port
    }

    fn log(&self) -> String {
        self.served.log()
    }
}

/// The simulator, `hil-sim serve`: it names its pty on stdout as
/// `serial: /dev/pts/N` and serves until its stdin closes.
pub struct HilSim {
    // Dropped first: closing stdin is the simulator's signal to stop.
    stdin: Option<ChildStdin>,
    served: Served,
}

impl HilSim {
    /// Starts `binary serve` (see [`paths::hil_sim_binary`]).
    pub fn serve(binary: &Path) -> Result<Self> {
        Self::serve_with(binary, &[], sim_pty)
    }

    /// Starts `binary serve --tcp 127.0.0.1:0`; [`Backend::port`] is then
    /// the address it listens on.
    pub fn serve_tcp(binary: &Path) -> Result<Self> {
        Self::serve_with(binary, &["--tcp", "127.0.0.1:0"], sim_tcp)
    }

    fn serve_with(
        binary: &Path,
        extra: &[&str],
        find_port: fn(&str) -> Option<String>,
    ) -> Result<Self> {
        if !binary.is_file() {
            bail!(
                "hil-sim binary {} is missing: build it with `cargo build -p helmsman-sim` \
                 (same target directory as the tests) or set HELMSMAN_HIL_SIM",
                binary.display()
            );
        }
        let mut command = Command::new(binary);
        command
            .arg("serve")
            .arg("--stdin-stop")
            .args(extra)
            .stdin(Stdio::piped());
        let served = Served::spawn(command, "hil-sim serve", find_port)?;
        let stdin = served
            .child
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .stdin
            .take();
        Ok(HilSim { stdin, served })
    }
}

/// Parses the simulator's `serial: /dev/pts/N`.
pub fn sim_pty(line: &str) -> Option<String> {
    let rest = line.trim().strip_prefix("serial:")?;
    rest.split_whitespace().next().map(str::to_string)
}

/// Parses the simulator's `tcp: HOST:PORT`.
pub fn sim_tcp(line: &str) -> Option<String> {
    let rest = line.trim().strip_prefix("tcp:")?;
    rest.split_whitespace().next().map(str::to_string)
}

impl Backend for HilSim {
    const NAME: &'static str = "hil-sim";

    fn start() -> Result<Self> {
        HilSim::serve(&paths::hil_sim_binary())
    }

    fn port(&self) -> &str {
        &self.served.port
    }

    fn log(&self) -> String {
        self.served.log()
    }
}

impl Drop for HilSim {
    fn drop(&mut self) {
        // Ask politely first; `Served::drop` kills whatever is left.
        drop(self.stdin.take());
        for _ in 0..20 {
            if matches!(self.served.try_wait(), Ok(Some(_))) {
                return;
            }
            thread::sleep(Duration::from_millis(25));
        }
    }
}

/// The first `name` on `PATH`.
fn which(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|candidate| candidate.is_file())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qemu_pty_line_is_parsed() {
        assert_eq!(
            qemu_pty("char device redirected to /dev/pts/7 (label serial0)").as_deref(),
            Some("/dev/pts/7")
        );
        assert_eq!(
            qemu_pty("QEMU 7.2.0 monitor - type 'help' for more information"),
            None
        );
    }

    #[test]
    fn sim_pty_line_is_parsed() {
        assert_eq!(sim_pty("serial: /dev/pts/3").as_deref(), Some("/dev/pts/3"));
        assert_eq!(sim_pty("scene: coil-only"), None);
        assert_eq!(
            sim_tcp("tcp: 127.0.0.1:40123").as_deref(),
            Some("127.0.0.1:40123")
        );
        assert_eq!(sim_tcp("serial: /dev/pts/3"), None);
    }

    #[test]
    fn missing_image_is_reported_not_skipped() {
        let err = Qemu::boot(Path::new("no/such/image.elf"))
            .err()
            .expect("booting a missing image must fail");
        assert!(err.to_string().contains("build-firmware"), "{err}");
    }
}
