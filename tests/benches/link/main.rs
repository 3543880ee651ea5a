//! Protocol costs against `hil-sim serve`, over a real pseudo-terminal and
//! over TCP on the loopback: round-trip latency of `Ping`, the telemetry
//! rate the link sustains with no lost sample, and (on the pty) the upload
//! of a 1000-segment program. Beside each transport's pings, the same
//! round trips to a bare echo thread over that transport ([`echo`]): the
//! floor that the kernel and the scheduler leave on this machine in this
//! run.
//!
//! ```sh
//! cargo bench -p helmsman-tests --bench link
//! ```
//!
//! The served `hil-sim` is built first, in release, by the same cargo
//! that runs the bench, and taken from where that build says it put it
//! (`CARGO_TARGET_DIR` or not); `HELMSMAN_HIL_SIM` names another binary.
//!
//! Wall-clock numbers only, printed as Markdown; nothing here asserts on
//! time. The served rig runs in real time, so every number includes the
//! simulator's own pacing (between ticks it waits on the link, and for a
//! moment after a request it polls instead), as a board's would include
//! its UART and tick.

use std::io::{ErrorKind, Read as _, Write as _};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::limits::MAX_TELEMETRY_HZ;
use helmsman_protocol::{DeviceMessage, HostMessage, Segment, Waveform, MAX_FRAME_LEN};
use helmsman_tests::{paths, Client, HilSim};
use serde_json::Value;

mod echo;

/// Pings before the measured ones (page faults, first scheduling).
const WARM_UP_PINGS: usize = 50;
/// Measured pings.
const PINGS: usize = 1000;
/// Segments of the uploaded program.
const SEGMENTS: usize = 1000;
/// Uploads measured.
const UPLOADS: usize = 3;
/// Telemetry rates tried, highest first (Hz).
const RATES_HZ: [u16; 4] = [MAX_TELEMETRY_HZ, 500, 250, 100];
/// How long each rate is listened to.
const LISTEN: Duration = Duration::from_secs(4);

fn main() -> Result<()> {
    // `cargo bench` passes `--bench` (and a filter, if any); nothing to parse.
    let binary = served_binary()?;
    let sim = HilSim::serve(&binary)?;
    let port = helmsman_tests::Backend::port(&sim).to_string();

    let (mut client, info) = Client::connect(&port)?;
    println!(
        "## Link costs against `hil-sim serve` ({} {})\n",
        info.firmware, info.firmware_version
    );
    let upload = uploads(&mut client)?;
    // Pings and telemetry read frames themselves (the client keeps events
    // but not their sequence numbers): the port can only be open once.
    drop(client);
    let pty_floor = echo::over_pty(WARM_UP_PINGS, PINGS)?;
    let pty = round_trips_and_telemetry(|| Line::open(&port))?;
    drop(sim);

    let sim = HilSim::serve_tcp(&binary)?;
    let addr = helmsman_tests::Backend::port(&sim).to_string();
    let tcp_floor = echo::over_tcp(WARM_UP_PINGS, PINGS)?;
    let tcp = round_trips_and_telemetry(|| Line::connect(&addr))?;

    println!("### Over a pty\n");
    print_link(&pty, &pty_floor);
    print_upload(&upload);
    println!("### Over TCP (loopback, `serve --tcp`)\n");
    print_link(&tcp, &tcp_floor);
    Ok(())
}

/// What one transport delivered: ping round trips and telemetry.
struct LinkCosts {
    /// Round trips, sorted, µs.
    rtt: Vec<f64>,
    telemetry: Vec<Listened>,
}

/// Pings, then every telemetry rate, each on a session of its own opened
/// by `open`.
fn round_trips_and_telemetry(open: impl Fn() -> Result<Line>) -> Result<LinkCosts> {
    let rtt = ping_round_trips(&mut Line::session(open()?)?)?;
    let telemetry = RATES_HZ
        .iter()
        .map(|&rate| listen(Line::session(open()?)?, rate))
        .collect::<Result<Vec<_>>>()?;
    Ok(LinkCosts { rtt, telemetry })
}

/// The `hil-sim` to serve: `HELMSMAN_HIL_SIM`, or the one a release build
/// of `helmsman-sim` leaves, wherever cargo's account of that build says
/// it is.
fn served_binary() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os("HELMSMAN_HIL_SIM") {
        return Ok(PathBuf::from(path));
    }
    // `cargo bench` names itself in CARGO to what it runs.
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = Command::new(&cargo)
        .args(["build", "--release", "--locked", "-p", "helmsman-sim"])
        .args([
            "--bin",
            "hil-sim",
            "--message-format=json-render-diagnostics",
        ])
        .current_dir(paths::repo_root())
        .stderr(Stdio::inherit())
        .output()
        .with_context(|| format!("cannot run {cargo:?} to build hil-sim"))?;
    if !output.status.success() {
        bail!("the release build of hil-sim failed ({})", output.status);
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    stdout
        .lines()
        .rev()
        .filter_map(|line| serde_json::from_str::<Value>(line).ok())
        .filter(|m| m["reason"] == "compiler-artifact" && m["target"]["name"] == "hil-sim")
        .find_map(|m| m["executable"].as_str().map(PathBuf::from))
        .context("the release build of helmsman-sim reported no hil-sim executable")
}

/// Round-trip times of `PINGS` pings, sorted, in microseconds.
fn ping_round_trips(line: &mut Line) -> Result<Vec<f64>> {
    for _ in 0..WARM_UP_PINGS {
        expect_ack(line.request(&HostMessage::Ping)?)?;
    }
    let mut rtt = Vec::with_capacity(PINGS);
    for _ in 0..PINGS {
        let t = Instant::now();
        let reply = line.request(&HostMessage::Ping)?;
        rtt.push(t.elapsed().as_secs_f64() * 1e6);
        expect_ack(reply)?;
    }
    rtt.sort_by(f64::total_cmp);
    Ok(rtt)
}

fn expect_ack(reply: DeviceMessage) -> Result<()> {
    match reply {
        DeviceMessage::Ack => Ok(()),
        other => bail!("Ping answered with {other:?}"),
    }
}

/// A program of `SEGMENTS` distinct, valid segments.
fn program() -> Vec<Segment> {
    (0..SEGMENTS)
        .map(|i| Segment {
            duration_us: 1000,
            repeat: 1,
            axes: [
                Waveform::constant((i % 20) as f32),
                Waveform::sine(5.0, 10.0, 0.0),
                Waveform::ZERO,
            ],
        })
        .collect()
}

/// Wall seconds of each upload (begin, every segment, commit; each acked).
fn uploads(client: &mut Client) -> Result<Vec<f64>> {
    let segments = program();
    let mut times = Vec::with_capacity(UPLOADS);
    for id in 1..=UPLOADS as u32 {
        let t = Instant::now();
        client.upload(id, &segments)?;
        times.push(t.elapsed().as_secs_f64());
    }
    let status = client.status()?;
    if status.program != Some(UPLOADS as u32) {
        bail!("after the uploads the device holds {:?}", status.program);
    }
    Ok(times)
}

/// What one telemetry rate delivered.
struct Listened {
    rate_hz: u16,
    seconds: f64,
    events: u64,
    /// Places where the event counter jumped by more than one.
    gaps: u64,
    /// Events the jumps skipped.
    lost: u64,
    /// Frames that failed to decode.
    damaged: u64,
}

/// A byte stream to the device: a pty or a TCP connection.
trait Port: std::io::Read + std::io::Write {}
impl<T: std::io::Read + std::io::Write> Port for T {}

/// How long a read waits, so that loops can watch their own deadlines.
const READ_TIMEOUT: Duration = Duration::from_millis(20);

/// The raw line: the port and a frame decoder, keeping sequence numbers.
struct Line {
    port: Box<dyn Port>,
    decoder: Decoder,
    seq: u16,
}

impl Line {
    /// Opens the pty at `path`.
    fn open(path: &str) -> Result<Line> {
        let port = serialport::new(path, 115_200)
            .timeout(READ_TIMEOUT)
            .open_native()
            .with_context(|| format!("opening {path}"))?;
        Ok(Line::over(Box::new(port)))
    }

    /// Connects to `addr` (`serve --tcp`), without Nagle's delay, as the
    /// simulator's side is.
    fn connect(addr: &str) -> Result<Line> {
        let stream =
            std::net::TcpStream::connect(addr).with_context(|| format!("connecting to {addr}"))?;
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(READ_TIMEOUT))?;
        Ok(Line::over(Box::new(stream)))
    }

    fn over(port: Box<dyn Port>) -> Line {
        Line {
            port,
            decoder: Decoder::new(),
            seq: 0x4000,
        }
    }

    /// Starts a session on `line`: a leading delimiter ends any partial
    /// frame from an earlier one, and `Hello` starts a new one (the device
    /// answers a sequence number it executed recently again instead of
    /// executing it, and every session here counts from the same number).
    fn session(mut line: Line) -> Result<Line> {
        line.port.write_all(&[0])?;
        match line.request(&HostMessage::Hello {
            version: helmsman_protocol::PROTOCOL_VERSION,
        })? {
            DeviceMessage::Info(_) => Ok(line),
            other => bail!("Hello answered with {other:?}"),
        }
    }

    fn send(&mut self, message: &HostMessage) -> Result<u16> {
        self.seq = self.seq.wrapping_add(1);
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(self.seq, message, &mut wire)
            .map_err(|e| anyhow::anyhow!("encoding {message:?}: {e:?}"))?;
        self.port.write_all(&wire[..n])?;
        self.port.flush()?;
        Ok(self.seq)
    }

    /// Reads what has arrived (waiting up to the port's timeout) and hands
    /// every decoded frame, or `None` for a damaged one, to `each`.
    fn read(&mut self, mut each: impl FnMut(Option<(u16, DeviceMessage)>)) -> Result<()> {
        let mut buf = [0u8; 1024];
        match self.port.read(&mut buf) {
            Ok(0) => bail!("the simulator closed the port"),
            Ok(n) => {
                for &b in &buf[..n] {
                    match self.decoder.push::<DeviceMessage>(b) {
                        Some(Ok(f)) => each(Some((f.seq, f.message))),
                        Some(Err(_)) => each(None),
                        None => {}
                    }
                }
                Ok(())
            }
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => Ok(()),
            Err(e) => Err(e).context("reading the link"),
        }
    }

    /// Sends `message` and reads until the reply to it, within two
    /// seconds; events read meanwhile are dropped.
    fn request(&mut self, message: &HostMessage) -> Result<DeviceMessage> {
        let seq = self.send(message)?;
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut reply = None;
        while reply.is_none() {
            if Instant::now() > deadline {
                bail!("no reply to {message:?}");
            }
            self.read(|f| match f {
                Some((_, DeviceMessage::Telemetry(_) | DeviceMessage::Fault(_))) => {}
                Some((s, m)) if s == seq => reply = Some(m),
                _ => {}
            })?;
        }
        Ok(reply.expect("set by the loop"))
    }

    /// Sends `message` and fails unless the device acks it.
    fn command(&mut self, message: &HostMessage) -> Result<()> {
        match self.request(message)? {
            DeviceMessage::Ack => Ok(()),
            other => bail!("{message:?} answered with {other:?}"),
        }
    }
}

/// Subscribes at `rate_hz` and counts telemetry events and the gaps in
/// their sequence numbers over [`LISTEN`].
fn listen(mut line: Line, rate_hz: u16) -> Result<Listened> {
    line.command(&HostMessage::Subscribe { rate_hz })?;
    let (mut events, mut gaps, mut lost, mut damaged) = (0u64, 0u64, 0u64, 0u64);
    let mut last: Option<u16> = None;
    let start = Instant::now();
    while start.elapsed() < LISTEN {
        line.read(|f| match f {
            Some((seq, DeviceMessage::Telemetry(_))) => {
                events += 1;
                if let Some(prev) = last {
                    let step = seq.wrapping_sub(prev);
                    if step != 1 {
                        gaps += 1;
                        lost += u64::from(step.wrapping_sub(1));
                    }
                }
                last = Some(seq);
            }
            Some(_) => {}
            None => damaged += 1,
        })?;
    }
    let seconds = start.elapsed().as_secs_f64();
    line.command(&HostMessage::Subscribe { rate_hz: 0 })?;
    Ok(Listened {
        rate_hz,
        seconds,
        events,
        gaps,
        lost,
        damaged,
    })
}

/// The `q`-quantile of sorted `v` (nearest rank).
fn quantile(v: &[f64], q: f64) -> f64 {
    let i = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[i]
}

fn print_link(costs: &LinkCosts, floor: &[f64]) {
    let rtt = &costs.rtt;
    println!("#### Ping round trip ({} requests, µs)\n", rtt.len());
    println!(
        "| to | min | median | mean | p99 | max | under 100 µs |\n|---|---|---|---|---|---|---|"
    );
    for (to, rtt) in [("`hil-sim serve`", &rtt[..]), ("a bare echo thread", floor)] {
        let mean = rtt.iter().sum::<f64>() / rtt.len() as f64;
        let fast = rtt.iter().filter(|&&t| t < 100.0).count();
        println!(
            "| {to} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {fast} |",
            rtt[0],
            quantile(rtt, 0.5),
            mean,
            quantile(rtt, 0.99),
            rtt[rtt.len() - 1]
        );
    }
    println!();

    println!("#### Telemetry ({:.0} s per rate)\n", LISTEN.as_secs_f64());
    println!(
        "| asked Hz | received Hz | events | gaps | lost | damaged |\n|---|---|---|---|---|---|"
    );
    for l in &costs.telemetry {
        println!(
            "| {} | {:.1} | {} | {} | {} | {} |",
            l.rate_hz,
            l.events as f64 / l.seconds,
            l.events,
            l.gaps,
            l.lost,
            l.damaged
        );
    }
    let best = costs
        .telemetry
        .iter()
        .filter(|l| l.events > 0 && l.lost == 0 && l.damaged == 0)
        .map(|l| l.rate_hz)
        .max();
    match best {
        Some(r) => println!("\nhighest rate with zero loss: {r} Hz\n"),
        None => println!("\nno rate tried was received without loss\n"),
    }
}

fn print_upload(upload: &[f64]) {
    let mut sorted = upload.to_vec();
    sorted.sort_by(f64::total_cmp);
    let requests = SEGMENTS + 2;
    let median = quantile(&sorted, 0.5);
    println!("#### Upload of a {SEGMENTS}-segment program ({requests} requests, each acked)\n");
    println!(
        "runs: {}; median {:.3} s, {:.0} µs per request\n",
        upload
            .iter()
            .map(|t| format!("{t:.3} s"))
            .collect::<Vec<_>>()
            .join(", "),
        median,
        median / requests as f64 * 1e6
    );
}
