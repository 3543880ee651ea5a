//! The client and the real device core across a faulty line
//! (`helmsman_host::fault`): bit flips, lost bytes, lost, repeated, reordered
//! and delayed frames, and a line cut in the middle of a frame.
//!
//! The device runs in memory behind a tap that records every frame its
//! decoder accepted and every frame it sent, so each test compares what the
//! host meant, what the line did and what the device acted on. Every test
//! is seeded: a failure names the seed that reproduces it.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use helmsman_firmware::preview::Preview;
use helmsman_firmware::{Config, Device, Identity};
use helmsman_host::client::{Client, Event, Options};
use helmsman_host::fault::{self, Faults, Gaps, LineStats};
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::{
    DeviceMessage, Frame, HostMessage, Info, Segment, Start, State, Waveform, MAX_FRAME_LEN,
    PROTOCOL_VERSION,
};
use tokio::io::{AsyncReadExt, AsyncWriteExt, DuplexStream};
use tokio::task::JoinHandle;

const TICK_HZ: u32 = 1000;
const CAPACITY: usize = 64;

fn config() -> Config {
    Config {
        tick_hz: TICK_HZ,
        ..Config::default()
    }
}

/// The device with what crossed its side of the line.
struct Bench {
    device: Device<CAPACITY>,
    /// The last tick run.
    tick: u64,
    /// Every frame the device's decoder accepted, in order.
    accepted: Vec<Frame<HostMessage>>,
    /// The event counter of every telemetry frame the device sent.
    telemetry: Vec<u16>,
}

/// Runs a device core in real time on `end` until the host side closes,
/// then hands it back for inspection.
fn spawn_device(end: DuplexStream) -> JoinHandle<Bench> {
    tokio::spawn(async move {
        let (mut rd, mut wr) = tokio::io::split(end);
        let mut bench = Bench {
            device: Device::new(
                config(),
                Identity {
                    firmware: "helmsman-test",
                    version: "0.1.0",
                    capabilities: Info::CAP_SIMULATED | Info::CAP_TELEMETRY,
                },
            ),
            tick: 0,
            accepted: Vec::new(),
            telemetry: Vec::new(),
        };
        // The same decoder the device runs, fed the same bytes: what it
        // accepts is exactly what the device acts on.
        let mut tap = Decoder::new();
        let mut out_tap = Decoder::new();
        let t0 = Instant::now();
        let mut current = [0f32; 3];
        let mut buf = [0u8; 1024];
        let mut period = tokio::time::interval(Duration::from_millis(1));
        loop {
            tokio::select! {
                r = rd.read(&mut buf) => match r {
                    Ok(0) | Err(_) => return bench,
                    Ok(n) => {
                        for &b in &buf[..n] {
                            if let Some(Ok(f)) = tap.push::<HostMessage>(b) {
                                bench.accepted.push(f);
                            }
                        }
                        bench.device.receive(bench.tick, &buf[..n]);
                    }
                },
                _ = period.tick() => {}
            }
            let now = (t0.elapsed().as_secs_f64() * f64::from(TICK_HZ)) as u64;
            // Replies first (they were queued by `receive`), then whatever
            // each tick queues, drained tick by tick as a UART would, so no
            // telemetry is overwritten while catching up.
            let mut out = Vec::new();
            drain(&mut bench, &mut out_tap, &mut out);
            while bench.tick < now {
                bench.tick += 1;
                current = bench.device.tick(bench.tick, current).current_ref_a;
                drain(&mut bench, &mut out_tap, &mut out);
            }
            if !out.is_empty() && wr.write_all(&out).await.is_err() {
                return bench;
            }
        }
    })
}

/// Moves the device's queued frames to `out`, noting telemetry counters.
fn drain(bench: &mut Bench, tap: &mut Decoder, out: &mut Vec<u8>) {
    let mut wire = [0u8; MAX_FRAME_LEN];
    while let Some(n) = bench.device.pop_tx(&mut wire) {
        for &b in &wire[..n] {
            if let Some(Ok(f)) = tap.push::<DeviceMessage>(b) {
                if matches!(f.message, DeviceMessage::Telemetry(_)) {
                    bench.telemetry.push(f.seq);
                }
            }
        }
        out.extend_from_slice(&wire[..n]);
    }
}

/// A device behind a faulty line: the host's end, its statistics and the device.
fn faulty_device(
    to_device: Faults,
    from_device: Faults,
    seed: u64,
) -> (DuplexStream, LineStats, JoinHandle<Bench>) {
    let (near, far) = tokio::io::duplex(64 * 1024);
    let bench = spawn_device(far);
    let (host, stats) = fault::wrap(near, to_device, from_device, seed);
    (host, stats, bench)
}

/// Short timeouts and many retries: the line loses a lot on purpose.
fn patient() -> Options {
    Options {
        timeout: Duration::from_millis(60),
        retries: 12,
        heartbeat: None,
        silence: Duration::from_secs(3),
        keeps_fields: true,
    }
}

/// What a bad serial line does: flipped bits, lost bytes, lost frames,
/// uneven latency.
fn line_noise() -> Faults {
    Faults {
        bit_flip: 0.004,
        drop_byte: 0.001,
        drop_frame: 0.03,
        max_delay: Duration::from_millis(2),
        ..Faults::NONE
    }
}

/// Line noise, and frames delivered twice in a row.
fn noise_and_duplicates() -> Faults {
    Faults {
        duplicate_frame: 0.08,
        ..line_noise()
    }
}

/// Line noise, and frames overtaken by the next one.
fn noise_and_reorders() -> Faults {
    Faults {
        reorder_frame: 0.08,
        ..line_noise()
    }
}

/// The device's rule for a repeated frame (`docs/protocol.md` §2): a frame
/// with the sequence number of one of the last `RECENT_FRAMES` executed
/// frames is answered, not executed; `Hello` is always executed and forgets
/// them; `Stop` and `EmergencyStop` are always executed, and recorded only
/// under a number not recorded yet.
fn executed(accepted: &[Frame<HostMessage>]) -> Vec<&HostMessage> {
    use helmsman_firmware::device::RECENT_FRAMES;
    let mut recent = std::collections::VecDeque::new();
    let mut out = Vec::new();
    for f in accepted {
        if matches!(f.message, HostMessage::Hello { .. }) {
            recent.clear();
        }
        let stop = matches!(f.message, HostMessage::Stop | HostMessage::EmergencyStop);
        let recorded = recent.contains(&f.seq);
        if recorded && !stop {
            continue;
        }
        out.push(&f.message);
        if recorded {
            continue;
        }
        if recent.len() == RECENT_FRAMES {
            recent.pop_front();
        }
        recent.push_back(f.seq);
    }
    out
}

/// Sends distinct commands through a line with `faults` both ways and
/// checks that the device acted on exactly those commands, once each, in
/// order. Returns the statistics of both directions.
async fn each_command_runs_once(faults: Faults, seed: u64) -> (fault::Stats, fault::Stats) {
    let (host, stats, bench) = faulty_device(faults, faults, seed);
    let client = Client::connect(host, patient()).await.expect("connect");
    // Distinct values, so a frame altered on the line cannot pass for another.
    let values: Vec<f32> = (1..=50).map(|k| k as f32 * 0.125).collect();
    for &v in &values {
        client
            .set_fields([v, -v / 2.0, v / 8.0])
            .await
            .unwrap_or_else(|e| panic!("seed {seed:#x}: set {v}: {e}"));
    }
    client.stop().await.expect("stop");
    drop(client);
    let bench = bench.await.unwrap();
    let sent: Vec<HostMessage> = values
        .iter()
        .map(|&v| HostMessage::SetWaveforms {
            axes: [v, -v / 2.0, v / 8.0].map(Waveform::constant),
        })
        .collect();
    // Nothing the device accepted differs from what the host sent.
    for f in &bench.accepted {
        let known = match &f.message {
            HostMessage::Hello { version } => *version == PROTOCOL_VERSION,
            HostMessage::Heartbeat | HostMessage::Stop => true,
            m => sent.contains(m),
        };
        assert!(known, "seed {seed:#x}: the device accepted {f:?}");
    }
    // Every command ran exactly once, in order; a stop, being idempotent,
    // may run again when the line repeats it.
    let mut ran: Vec<&HostMessage> = executed(&bench.accepted)
        .into_iter()
        .filter(|m| matches!(m, HostMessage::SetWaveforms { .. } | HostMessage::Stop))
        .collect();
    ran.dedup_by(|a, b| a == b && matches!(a, HostMessage::Stop));
    let mut want: Vec<&HostMessage> = sent.iter().collect();
    want.push(&HostMessage::Stop);
    assert!(ran == want, "seed {seed:#x}: the device ran\n{ran:?}");
    (stats.to_device(), stats.from_device())
}

#[tokio::test]
async fn corrupted_and_lost_frames_are_rejected_and_each_command_runs_once() {
    let (up, down) = each_command_runs_once(line_noise(), 0x5eed_0001).await;
    // The line really was bad, both ways.
    assert!(up.frames_damaged >= 5 && up.frames_dropped > 0, "{up:?}");
    assert!(
        down.frames_damaged >= 3 && down.frames_dropped > 0,
        "{down:?}"
    );
    println!("to device: {up:?}\nfrom device: {down:?}");
}

#[tokio::test]
async fn duplicated_frames_run_once() {
    let (up, down) = each_command_runs_once(noise_and_duplicates(), 0x5eed_0002).await;
    assert!(up.frames_duplicated > 0 && down.frames_duplicated > 0);
    println!("to device: {up:?}\nfrom device: {down:?}");
}

#[tokio::test]
async fn reordered_frames_run_once() {
    let (up, down) = each_command_runs_once(noise_and_reorders(), 0x5eed_0003).await;
    assert!(
        up.frames_reordered > 0 && down.frames_reordered > 0,
        "{up:?} {down:?}"
    );
    println!("to device: {up:?}\nfrom device: {down:?}");
}

/// A copy of a request that the line delivers after the next request (a
/// duplicate that is also reordered) is answered again, not executed again:
/// the device remembers the last few frames it executed, not just the last.
/// A serial line never does this; a bridge that retransmits on its own
/// (some TCP or radio links) could.
#[tokio::test]
async fn a_late_duplicate_is_not_executed_again() {
    let faults = Faults {
        duplicate_frame: 0.1,
        reorder_frame: 0.1,
        ..line_noise()
    };
    each_command_runs_once(faults, 0x5eed_0001).await;
}

/// A small deterministic program from `seed`: constants, sines and squares
/// well inside the limits, 5 to 40 ms a segment.
fn program(seed: u64) -> Vec<Segment> {
    let mut x = seed;
    let mut next = move |n: u64| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 33) % n
    };
    let count = 1 + next(6) as usize;
    (0..count)
        .map(|_| {
            let wave = |k: u64, a: f32| match k {
                0 => Waveform::constant(a),
                1 => Waveform::sine(a.abs().min(5.0), 5.0, 90.0),
                _ => Waveform::square(a.abs(), 20.0, 180.0),
            };
            let a = (next(200) as f32 - 100.0) / 10.0;
            Segment {
                duration_us: 5_000 + 1_000 * next(36) as u32,
                repeat: 1 + next(3) as u16,
                axes: [
                    wave(next(3), a),
                    wave(next(3), a / 2.0),
                    wave(next(3), a / 4.0),
                ],
            }
        })
        .collect()
}

/// Runs the device's stored program `id` offline, tick by tick, and checks
/// every setpoint against the preview of `segments`.
fn plays_exactly(bench: &mut Bench, id: u32, segments: &[Segment]) -> Result<(), String> {
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(
        60_000,
        &HostMessage::Run {
            id,
            start: Start::Now,
        },
        &mut wire,
    )
    .map_err(|e| format!("{e:?}"))?;
    let t = bench.tick;
    // A delimiter first ends whatever partial frame a cut line left behind.
    bench.device.receive(t, &[0]);
    bench.device.receive(t, &wire[..n]);
    let mut reply = None;
    let mut d = Decoder::new();
    while let Some(n) = bench.device.pop_tx(&mut wire) {
        for &b in &wire[..n] {
            if let Some(Ok(f)) = d.push::<DeviceMessage>(b) {
                if f.seq == 60_000 {
                    reply = Some(f.message);
                }
            }
        }
    }
    if reply != Some(DeviceMessage::Ack) {
        return Err(format!("Run answered {reply:?}"));
    }
    let mut current = [0f32; 3];
    let mut next = t + 1;
    for (k, s) in Preview::new(config(), segments)
        .map_err(|e| format!("{e:?}"))?
        .enumerate()
    {
        let out = bench.device.tick(next, current);
        next += 1;
        current = out.current_ref_a;
        if out.setpoint_mt != s.setpoint_mt {
            return Err(format!(
                "tick {k}: device {:?}, preview {:?}",
                out.setpoint_mt, s.setpoint_mt
            ));
        }
    }
    // The preview ends on the tick whose setpoint is zero; the device is
    // idle after one more, which drives the coils to it.
    bench.device.tick(next, current);
    Ok(())
}

#[tokio::test]
async fn a_program_upload_arrives_intact_or_not_at_all() {
    let mut intact = 0;
    let mut damaged_frames = 0;
    for trial in 0..10u64 {
        let seed = 0xA11_0000 + trial;
        let segments = program(seed);
        let (host, stats, bench) =
            faulty_device(noise_and_duplicates(), noise_and_reorders(), seed);
        let id = 100 + trial as u32;
        let result = match Client::connect(host, patient()).await {
            Ok(client) => client.upload(id, &segments).await,
            Err(e) => Err(e),
        };
        let mut bench = bench.await.unwrap();
        damaged_frames += stats.to_device().frames_damaged;
        match bench.device.status().program {
            Some(stored) => {
                assert_eq!(stored, id, "seed {seed:#x}");
                plays_exactly(&mut bench, id, &segments)
                    .unwrap_or_else(|e| panic!("seed {seed:#x}: stored program differs: {e}"));
                intact += 1;
            }
            // Only a failed upload may leave nothing stored.
            None => assert!(result.is_err(), "seed {seed:#x}: acked but not stored"),
        }
        if let Err(e) = &result {
            // A refusal would mean a damaged segment got through.
            assert!(e.is_link(), "seed {seed:#x}: {e}");
        }
    }
    assert!(intact >= 8, "only {intact} of 10 uploads got through");
    assert!(damaged_frames > 0, "the line damaged nothing");
}

#[tokio::test]
async fn a_line_cut_mid_upload_leaves_the_stored_program_untouched() {
    let old = program(1);
    let new = program(2);
    let mut outcomes = BTreeSet::new();
    // Cut points spread over two uploads of about 1.4 KB each.
    for cut in [20u64, 137, 333, 512, 801, 1207, 1555, 1801, 2222, 2600] {
        let to_device = Faults {
            disconnect_after: Some(cut),
            ..Faults::NONE
        };
        let (host, stats, bench) = faulty_device(to_device, Faults::NONE, cut);
        let first = match Client::connect(host, patient()).await {
            Ok(client) => {
                let first = client.upload(1, &old).await;
                let second = client.upload(2, &new).await;
                (
                    first.map_err(|e| e.is_link()),
                    second.map_err(|e| e.is_link()),
                )
            }
            Err(e) => (Err(e.is_link()), Err(e.is_link())),
        };
        let mut bench = bench.await.unwrap();
        let s = stats.to_device();
        let (first, second) = first;
        // Every failure is the link's, never a refusal of damaged data.
        assert!(first != Err(false) && second != Err(false), "cut at {cut}");
        let stored = bench.device.status().program;
        match stored {
            None => assert!(first.is_err(), "cut at {cut}"),
            Some(1) => {
                assert!(second.is_err(), "cut at {cut}");
                plays_exactly(&mut bench, 1, &old).unwrap();
            }
            Some(2) => plays_exactly(&mut bench, 2, &new).unwrap(),
            Some(other) => panic!("cut at {cut}: program {other} stored"),
        }
        if s.disconnected {
            // The device saw the line end in the middle of a frame.
            assert!(second.is_err(), "cut at {cut}");
        }
        // Nothing runs that the host did not start.
        assert_eq!(bench.device.state(), State::Idle, "cut at {cut}");
        outcomes.insert(stored);
    }
    // The cuts fell before, between and (for the last) after the uploads.
    assert!(
        outcomes.contains(&None) && outcomes.contains(&Some(1)),
        "{outcomes:?}"
    );
}

#[tokio::test]
async fn telemetry_lost_on_the_line_is_detected_and_counted() {
    let seed = 0x7e1e_0001;
    let down = Faults {
        drop_frame: 0.05,
        bit_flip: 0.001,
        duplicate_frame: 0.02,
        reorder_frame: 0.02,
        ..Faults::NONE
    };
    let (host, stats, bench) = faulty_device(Faults::NONE, down, seed);
    let client = Client::connect(host, patient()).await.expect("connect");
    let mut events = client.events();
    client.set_fields([5.0, 0.0, 0.0]).await.expect("set");
    client.subscribe(500).await.expect("subscribe");
    let mut gaps = Gaps::new();
    let mut received = BTreeSet::new();
    let deadline = tokio::time::Instant::now() + Duration::from_millis(800);
    while let Ok(ev) = tokio::time::timeout_at(deadline, events.recv()).await {
        if let Ok(Event::Telemetry { counter, .. }) = ev {
            gaps.push(counter);
            received.insert(counter);
        }
    }
    client.subscribe(0).await.expect("unsubscribe");
    client.stop().await.expect("stop");
    drop(client);
    let bench = bench.await.unwrap();
    assert_eq!(bench.device.dropped_frames(), 0, "the host kept up");
    let (first, last) = (
        *received.first().expect("telemetry"),
        *received.last().unwrap(),
    );
    // Ground truth from the device's side of the line: sent, never arrived.
    let lost_on_line = bench
        .telemetry
        .iter()
        .filter(|c| (first..=last).contains(*c) && !received.contains(*c))
        .count() as u64;
    assert!(lost_on_line > 0, "nothing lost: {:?}", stats.from_device());
    assert_eq!(gaps.lost(), lost_on_line, "seed {seed:#x}");
    assert_eq!(gaps.received(), received.len() as u64);
    println!(
        "{} samples, {} lost in {} gaps; line {:?}",
        gaps.received(),
        gaps.lost(),
        gaps.gaps(),
        stats.from_device()
    );
}

#[tokio::test]
async fn a_run_counts_its_lost_samples_through_a_reordering_line() {
    let seed = 0x7e1e_0002;
    let (host, _stats, bench) = faulty_device(Faults::NONE, noise_and_reorders(), seed);
    let client = Client::connect(host, patient()).await.expect("connect");
    let program =
        helmsman_host::gait::parse_str("[[step]]\nduration = \"0.4 s\"\ny = \"5 mT\"\n", "t")
            .unwrap();
    let options = helmsman_host::run::RunOptions {
        telemetry_hz: 250,
        ..Default::default()
    };
    let report = helmsman_host::run::run_program(
        &client,
        &program,
        &options,
        &mut (),
        std::future::pending(),
    )
    .await
    .expect("run");
    drop(client);
    let bench = bench.await.unwrap();
    // The device sent this many samples; the host cannot have lost more.
    let sent = bench.telemetry.len() as u64;
    let got = report.samples.len() as u64;
    let mut ticks: Vec<u64> = report.samples.iter().map(|s| s.telemetry.tick).collect();
    ticks.sort_unstable();
    ticks.dedup();
    assert_eq!(
        ticks.len() as u64,
        got,
        "a repeated sample was recorded twice"
    );
    // Lost: sent by the device while the run followed it, never received.
    // The run listens from before the start to the final idle sample, so
    // at most the samples after that one are not counted.
    assert!(
        report.lost_samples <= sent - got && report.lost_samples > 0,
        "{} lost reported, {sent} sent, {got} received",
        report.lost_samples
    );
}
