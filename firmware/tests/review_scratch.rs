//! Scratch tests for the safety review (to be deleted).

use helmsman_firmware::{Config, Device, Identity, Output};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    frame, DeviceMessage, HostMessage, NackReason, Segment, Shape, Start, Status, Waveform,
    MAX_FRAME_LEN,
};
use proptest::prelude::*;

const IDENTITY: Identity = Identity {
    firmware: "scratch",
    version: "0",
    capabilities: 0,
};

fn cfg() -> Config {
    if std::env::var("CFG2").is_ok() {
        return Config { magnitude_limit_mt: Some(22.0), ..Config::default() };
    }
    Config {
        tick_hz: 1000,
        magnitude_limit_mt: Some(22.0),
        slew_mt_per_s: [500.0, 300.0, 700.0],
        ..Config::default()
    }
}

#[derive(Debug, Clone)]
enum Ev {
    Msg(u16, HostMessage),
    Ticks(u16),
}

struct Run {
    dev: Device<4>,
    now: u64,
    measured: [f32; 3],
    outs: Vec<Output>,
    statuses: Vec<Status>,
    replies: Vec<Option<DeviceMessage>>,
    violations: Vec<String>,
}

fn drain(dev: &mut Device<4>, seq: u16) -> Option<DeviceMessage> {
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut d = frame::Decoder::new();
    let mut reply = None;
    while let Some(n) = dev.pop_tx(&mut wire) {
        for &b in &wire[..n] {
            if let Some(Ok(f)) = d.push::<DeviceMessage>(b) {
                let f: frame::Frame<DeviceMessage> = f;
                if f.seq == seq
                    && !matches!(
                        f.message,
                        DeviceMessage::Telemetry(_) | DeviceMessage::Fault(_)
                    )
                {
                    reply = Some(f.message);
                }
            }
        }
    }
    reply
}

fn play(events: &[Ev], base: u64) -> Run {
    let c = cfg();
    let mut r = Run {
        dev: Device::new(c, IDENTITY),
        now: base,
        measured: [0.0; 3],
        outs: vec![],
        statuses: vec![],
        replies: vec![],
        violations: vec![],
    };
    let sc = r.dev.config().clone();
    let step: Vec<f32> = (0..3)
        .map(|i| sc.slew_mt_per_s[i] / sc.tick_hz as f32)
        .collect();
    let mut prev = [0f32; 3];
    let mut estop = false;
    let mut wire = [0u8; MAX_FRAME_LEN];
    for e in events {
        match e {
            Ev::Msg(seq, m) => {
                if matches!(m, HostMessage::EmergencyStop) {
                    estop = true;
                }
                let n = frame::encode(*seq, m, &mut wire).unwrap();
                r.dev.receive(r.now, &wire[..n]);
                r.replies.push(drain(&mut r.dev, *seq));
                r.statuses.push(r.dev.status());
            }
            Ev::Ticks(k) => {
                for _ in 0..*k {
                    r.now = r.now.saturating_add(1);
                    let out = r.dev.tick(r.now, r.measured);
                    let s = out.setpoint_mt;
                    for i in 0..3 {
                        if !(s[i].abs() <= sc.limits_mt[i]) {
                            r.violations
                                .push(format!("limit axis {i} {s:?} at {}", r.now));
                        }
                        let d = (s[i] - prev[i]).abs();
                        if d > step[i] * 1.0001 + 1e-6
                            && !(s == [0.0; 3] && (estop || r.dev.fault().is_some()))
                        {
                            r.violations
                                .push(format!("slew axis {i} {prev:?} -> {s:?} at {}", r.now));
                        }
                    }
                    let norm = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                    if norm > 22.0 * 1.00001 {
                        r.violations
                            .push(format!("magnitude {norm} {s:?} at {}", r.now));
                    }
                    if r.dev.status().state == helmsman_protocol::State::Faulted
                        && (out.drivers_enabled || s != [0.0; 3])
                    {
                        r.violations
                            .push(format!("faulted but driving at {}", r.now));
                    }
                    prev = s;
                    estop = false;
                    r.measured = out.current_ref_a;
                    r.outs.push(out);
                }
                // drain events so the outbox never decides anything
                drain(&mut r.dev, 0xffff);
                r.statuses.push(r.dev.status());
            }
        }
    }
    r
}

fn valid_wf() -> impl Strategy<Value = Waveform> {
    prop_oneof![
        (-20.0f32..20.0).prop_map(Waveform::constant),
        (
            -10.0f32..10.0,
            -10.0f32..10.0,
            0.001f32..5.0,
            -360.0f32..360.0
        )
            .prop_map(|(a, o, f, p)| Waveform {
                offset_mt: o,
                ..Waveform::sine(a, f, p)
            }),
        (
            -10.0f32..10.0,
            -10.0f32..10.0,
            0.001f32..300.0,
            -360.0f32..360.0,
            0.01f32..0.99
        )
            .prop_map(|(a, o, f, p, d)| Waveform {
                shape: Shape::Square { duty: d },
                offset_mt: o,
                ..Waveform::square(a, f, p)
            }),
        (-15.0f32..15.0, -15.0f32..15.0, 0.05f32..2.0)
            .prop_map(|(a, b, d)| Waveform::ramp(a, b, d)),
        Just(Waveform::constant(30.0)),
        Just(Waveform::constant(-25.0)),
        Just(Waveform::constant(15.0)),
    ]
}

fn any_f() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        -40.0f32..40.0,
    ]
}

fn wild_wf() -> impl Strategy<Value = Waveform> {
    let shape = prop_oneof![
        Just(Shape::Constant),
        any_f().prop_map(|duty| Shape::Square { duty }),
        Just(Shape::Sine),
        Just(Shape::Ramp),
    ];
    (shape, any_f(), any_f(), any_f(), any_f()).prop_map(|(shape, a, o, f, p)| Waveform {
        shape,
        amplitude_mt: a,
        offset_mt: o,
        frequency_hz: f,
        phase_deg: p,
    })
}

fn wf() -> impl Strategy<Value = Waveform> {
    prop_oneof![4 => valid_wf(), 1 => wild_wf()]
}

fn seg() -> impl Strategy<Value = Segment> {
    (
        prop_oneof![1u32..3_000, 1u32..300_000],
        prop_oneof![1u16..4, Just(1u16)],
        prop::array::uniform3(wf()),
    )
        .prop_map(|(duration_us, repeat, axes)| Segment {
            duration_us,
            repeat,
            axes,
        })
}

#[derive(Debug, Clone)]
enum G {
    Msg(Option<u16>, HostMessage),
    Upload(u32, Vec<Segment>),
    Ticks(u16),
    RunAt(u32, u64),
}

fn message() -> impl Strategy<Value = HostMessage> {
    prop_oneof![
        1 => Just(HostMessage::Ping),
        1 => prop_oneof![Just(4u8), any::<u8>()].prop_map(|version| HostMessage::Hello { version }),
        4 => prop::array::uniform3(wf()).prop_map(|axes| HostMessage::SetWaveforms { axes }),
        1 => (0u32..3, 0u16..5, any::<u32>()).prop_map(|(id, segments, checksum)| {
            HostMessage::ProgramBegin {
                id,
                segments,
                checksum,
            }
        }),
        1 => (0u16..5, seg()).prop_map(|(index, segment)| HostMessage::ProgramSegment { index, segment }),
        1 => (0u32..3).prop_map(|id| HostMessage::ProgramCommit { id }),
        3 => (0u32..3, prop::option::of(prop_oneof![0u64..3000, any::<u64>()])).prop_map(|(id, at)| {
            HostMessage::Run {
                id,
                start: at.map_or(Start::Now, Start::AtTick),
            }
        }),
        2 => Just(HostMessage::Stop),
        1 => Just(HostMessage::EmergencyStop),
        2 => Just(HostMessage::ClearFault),
        1 => Just(HostMessage::GetStatus),
        1 => (0u16..1200).prop_map(|rate_hz| HostMessage::Subscribe { rate_hz }),
        1 => Just(HostMessage::Heartbeat),
    ]
}

fn g() -> impl Strategy<Value = G> {
    prop_oneof![
        5 => (prop::option::of(0u16..6), message()).prop_map(|(s, m)| G::Msg(s, m)),
        2 => ((0u32..3), prop::collection::vec(seg(), 1..4)).prop_map(|(id, s)| G::Upload(id, s)),
        3 => prop_oneof![1u16..50, 1u16..1500].prop_map(G::Ticks),
        2 => (0u32..3, prop_oneof![0u64..3, 0u64..2000, Just(u64::MAX / 2)]).prop_map(|(i, o)| G::RunAt(i, o)),
    ]
}

fn expand(gs: &[G], base: u64) -> Vec<Ev> {
    let mut t = base;
    let mut seq: u16 = 100;
    let mut next = |s: &mut u16| {
        *s = s.wrapping_add(1);
        *s
    };
    let mut out = vec![];
    for g in gs {
        match g {
            G::Msg(s, m) => out.push(Ev::Msg(s.unwrap_or_else(|| next(&mut seq)), m.clone())),
            G::Upload(id, segs) => {
                out.push(Ev::Msg(
                    next(&mut seq),
                    HostMessage::ProgramBegin {
                        id: *id,
                        segments: segs.len() as u16,
                        checksum: program_checksum(segs),
                    },
                ));
                for (i, s) in segs.iter().enumerate() {
                    out.push(Ev::Msg(
                        next(&mut seq),
                        HostMessage::ProgramSegment {
                            index: i as u16,
                            segment: *s,
                        },
                    ));
                }
                out.push(Ev::Msg(
                    next(&mut seq),
                    HostMessage::ProgramCommit { id: *id },
                ));
            }
            G::Ticks(k) => { t = t.saturating_add(*k as u64); out.push(Ev::Ticks(*k)) }
            G::RunAt(id, o) => out.push(Ev::Msg(next(&mut seq), HostMessage::Run { id: *id, start: Start::AtTick(t.saturating_add(*o)) })),
        }
    }
    out
}

fn same_out(a: &Output, b: &Output) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn same_status(a: &Status, b: &Status) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: std::env::var("CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(300), ..ProptestConfig::default() })]

    #[test]
    fn invariants_and_nack_changes_nothing(gs in prop::collection::vec(g(), 1..30), high in any::<bool>()) {
        let skip_hello = std::env::var("SKIP_HELLO").is_ok();
        let base = if high { u64::MAX - 20_000 } else { 0 };
        let events = expand(&gs, base);
        let a = play(&events, base);
        prop_assert!(a.violations.is_empty(), "{:?}", a.violations);
        // Differential: every refused message (but the two commit failures
        // the protocol says discard the upload) replaced by a Ping under
        // the same number must give the same outputs and statuses.
        let mut mi = 0;
        for (k, e) in events.iter().enumerate() {
            if let Ev::Msg(seq, m) = e {
                let reply = a.replies[mi].clone();
                mi += 1;
                let nack = matches!(reply, Some(DeviceMessage::Nack(r)) if !matches!(r,
                    NackReason::IncompleteProgram { .. } | NackReason::ChecksumMismatch { .. }));
                if !nack || matches!(m, HostMessage::Stop | HostMessage::EmergencyStop) {
                    continue;
                }
                if skip_hello && matches!(m, HostMessage::Hello { .. }) {
                    continue;
                }
                let mut ev2 = events.clone();
                ev2[k] = Ev::Msg(*seq, HostMessage::Ping);
                let b = play(&ev2, base);
                let mut first = None;
                for (i, (x, y)) in a.outs.iter().zip(&b.outs).enumerate() {
                    if !same_out(x, y) { first = Some(i); break; }
                }
                let st = a.statuses.iter().zip(&b.statuses).position(|(x, y)| !same_status(x, y));
                prop_assert!(first.is_none() && st.is_none(),
                    "refused {m:?} (seq {seq}, {reply:?}) at event {k} changed things: out tick {first:?}, status {st:?}\n{:?}\n{:?}",
                    st.map(|i| &a.statuses[i]), st.map(|i| &b.statuses[i]));
            }
        }
    }
}

#[test]
fn ramp_down_bound_scan() {
    use helmsman_firmware::limiter::Limiter;
    let mut worst = 0i64;
    for tick_hz in [1000u32, 2000, 5000, 8000, 10_000, 20_000, 48_000] {
        for slew_i in 1..400 {
            let slew = slew_i as f32 * 2.5;
            let c = Config {
                tick_hz,
                slew_mt_per_s: [slew; 3],
                ..Config::default()
            }
            .sanitized();
            let bound = c.ramp_down_ticks();
            let mut l = Limiter::new(&c);
            for _ in 0..10_000_000 {
                if l.setpoint() == [30.0, 25.0, 15.0] {
                    break;
                }
                l.step([30.0, 25.0, 15.0]);
            }
            let mut n = 0u64;
            while !l.is_zero() {
                l.step([0.0; 3]);
                n += 1;
            }
            if n > bound && slew >= 20.0 {
                println!("VIOLATION tick {tick_hz} slew {slew}: {n} ticks, bound {bound}");
            }
            if n as i64 - bound as i64 > worst {
                worst = n as i64 - bound as i64;
                println!("tick {tick_hz} slew {slew}: {n} ticks, bound {bound}");
            }
        }
    }
    assert!(worst <= 0, "worst excess {worst}");
}

fn send(dev: &mut Device<4>, now: u64, seq: u16, m: &HostMessage) {
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(seq, m, &mut wire).unwrap();
    dev.receive(now, &wire[..n]);
}

fn all_replies(dev: &mut Device<4>) -> Vec<(u16, DeviceMessage)> {
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut d = frame::Decoder::new();
    let mut v = vec![];
    while let Some(n) = dev.pop_tx(&mut wire) {
        for &b in &wire[..n] {
            if let Some(Ok(f)) = d.push::<DeviceMessage>(b) {
                let f: frame::Frame<DeviceMessage> = f;
                v.push((f.seq, f.message));
            }
        }
    }
    v
}

#[test]
fn near_u64_max_programs() {
    let segs = [
        Segment {
            duration_us: 100,
            repeat: 3,
            axes: [
                Waveform::square(10.0, 900.0, 0.0),
                Waveform::constant(25.0),
                Waveform::sine(1.0, 50.0, 0.0),
            ],
        },
        Segment {
            duration_us: 300,
            repeat: 2,
            axes: [
                Waveform::constant(-30.0),
                Waveform::ZERO,
                Waveform::constant(-15.0),
            ],
        },
    ];
    for start in [u64::MAX - 50, u64::MAX - 1, u64::MAX] {
        let mut dev: Device<4> = Device::new(Config::default(), IDENTITY);
        let base = u64::MAX - 1000;
        send(
            &mut dev,
            base,
            1,
            &HostMessage::ProgramBegin {
                id: 1,
                segments: 2,
                checksum: program_checksum(&segs),
            },
        );
        send(
            &mut dev,
            base,
            2,
            &HostMessage::ProgramSegment {
                index: 0,
                segment: segs[0],
            },
        );
        send(
            &mut dev,
            base,
            3,
            &HostMessage::ProgramSegment {
                index: 1,
                segment: segs[1],
            },
        );
        send(&mut dev, base, 4, &HostMessage::ProgramCommit { id: 1 });
        send(
            &mut dev,
            base,
            5,
            &HostMessage::Run {
                id: 1,
                start: Start::AtTick(start),
            },
        );
        let r = all_replies(&mut dev);
        assert!(r.iter().all(|(_, m)| *m == DeviceMessage::Ack), "{r:?}");
        let mut now = base;
        let mut meas = [0f32; 3];
        for _ in 0..3000 {
            now = now.saturating_add(1);
            send(
                &mut dev,
                now,
                6 + (now % 100) as u16,
                &HostMessage::Heartbeat,
            );
            let out = dev.tick(now, meas);
            meas = out.current_ref_a;
            for i in 0..3 {
                assert!(out.setpoint_mt[i].abs() <= [30.0, 25.0, 15.0][i]);
            }
            all_replies(&mut dev);
        }
        println!(
            "start {start}: state {:?} seg {:?} sp {:?} fault {:?}",
            dev.state(),
            dev.status().segment,
            dev.status().setpoint_mt,
            dev.fault()
        );
    }
}

#[test]
fn estop_ack_overtakes_queued_replies() {
    let mut dev: Device<4> = Device::new(Config::default(), IDENTITY);
    for s in 1..=6u16 {
        send(&mut dev, 0, s, &HostMessage::Ping);
    }
    send(&mut dev, 0, 7, &HostMessage::EmergencyStop);
    let r = all_replies(&mut dev);
    println!("{r:?}");
    assert_eq!(r[0], (7, DeviceMessage::Ack));
}

#[test]
fn a_refused_hello_lets_a_late_duplicate_execute_again() {
    use helmsman_protocol::State;
    let hold = HostMessage::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    };
    // `with_bad_hello`: false is the control, true the defect.
    let run = |with_bad_hello: bool| -> (State, Vec<(u16, DeviceMessage)>) {
        let mut dev: Device<4> = Device::new(Config::default(), IDENTITY);
        let (mut now, mut meas) = (0u64, [0f32; 3]);
        let mut ticks = |dev: &mut Device<4>, n: u32, now: &mut u64| {
            for _ in 0..n {
                *now += 1;
                meas = dev.tick(*now, meas).current_ref_a;
            }
        };
        send(&mut dev, now, 1, &hold);
        ticks(&mut dev, 300, &mut now);
        send(&mut dev, now, 2, &HostMessage::Stop);
        ticks(&mut dev, 300, &mut now);
        assert_eq!(dev.state(), State::Idle);
        all_replies(&mut dev);
        if with_bad_hello {
            send(&mut dev, now, 3, &HostMessage::Hello { version: 3 });
        }
        // A late duplicate of frame 1 (a bridge's copy, or a retransmission).
        send(&mut dev, now, 1, &hold);
        let replies = all_replies(&mut dev);
        ticks(&mut dev, 300, &mut now);
        (dev.state(), replies)
    };
    // Control: the duplicate is answered from the window, not executed.
    assert_eq!(run(false).0, State::Idle);
    // After a Hello that is refused (Nack(VersionMismatch)), the same
    // duplicate is executed: the field comes back on after the Stop.
    let (state, replies) = run(true);
    assert_eq!(replies[0], (3, DeviceMessage::Nack(NackReason::VersionMismatch { device: 4 })));
    assert_eq!(state, State::Idle, "late duplicate of frame 1 re-executed; replies {replies:?}");
}

#[test]
fn the_link_loss_ramp_can_outlast_ramp_down_ticks() {
    // 20 kHz control, 25 mT/s slew (a slow, large coil): the documented
    // bound is ceil(30 / 25 * 20000) + 1 = 24001 ticks.
    let c = Config {
        tick_hz: 20_000,
        slew_mt_per_s: [25.0; 3],
        ..Config::default()
    };
    let mut dev: Device<4> = Device::new(c, IDENTITY);
    let bound = dev.config().ramp_down_ticks();
    let (mut now, mut meas) = (0u64, [0f32; 3]);
    send(&mut dev, now, 1, &HostMessage::SetWaveforms {
        axes: [Waveform::constant(30.0), Waveform::ZERO, Waveform::ZERO],
    });
    let mut seq = 2u16;
    while dev.status().setpoint_mt[0] != 30.0 {
        now += 1;
        if now % 1000 == 0 {
            send(&mut dev, now, seq, &HostMessage::Heartbeat);
            seq += 1;
        }
        meas = dev.tick(now, meas).current_ref_a;
        all_replies(&mut dev);
    }
    // The host falls silent.
    while dev.fault().is_none() {
        now += 1;
        meas = dev.tick(now, meas).current_ref_a;
    }
    let latched = dev.fault().unwrap().tick;
    while dev.status().setpoint_mt != [0.0; 3] {
        now += 1;
        meas = dev.tick(now, meas).current_ref_a;
    }
    let took = now - latched;
    assert!(took <= bound, "link-loss ramp took {took} ticks, bound {bound}");
}
