//! The device's promises, checked on every tick of random sessions: a
//! host that sends valid, out-of-range, non-finite and out-of-order
//! requests under repeated and stale sequence numbers, uploads programs
//! and runs them now, soon or at the far end of the tick counter, and lets
//! ticks pass, against the coils' R-L plant.
//!
//! On every tick, whatever was sent:
//! * each axis within its limit and |B| within the magnitude limit;
//! * each axis moved by no more than its slew step (and the step's `f32`
//!   rounding), except to zero on the tick an emergency stop or a fault
//!   cuts the drivers;
//! * a latched fault drives nothing: drivers off and a zero setpoint;
//! * an emergency stop, of any protocol version and under any sequence
//!   number, is acked and leaves the device faulted at zero before the
//!   next tick.
//!
//! And a refused request changes nothing (`docs/protocol.md` §4): each
//! session is played again with one refused request replaced by a `Ping`
//! of the same protocol version under the same sequence number, and every
//! tick's output and every status must be the same. Requests of other
//! versions are among them: refused, except an emergency stop, which is
//! executed from any version. Excepted are what the protocol says a refusal
//! does: a failed commit discards the upload, and `Stop` and
//! `EmergencyStop` are always executed.
//!
//! `PROPTEST_CASES=20000 cargo test -p helmsman-firmware --test device_invariants`
//! runs longer.

mod common;

use common::{any_waveform, proptest_config, Plant, IDENTITY};
use helmsman_firmware::{Config, Device, Output};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    frame, DeviceMessage, HostMessage, NackReason, Segment, Shape, Start, State, Status, Waveform,
    MAX_FRAME_LEN,
};
use proptest::prelude::*;

/// The device's capacity here: small, so that uploads also overflow it.
const CAPACITY: usize = 4;

/// The magnitude limit of the second configuration, mT.
const MAGNITUDE_MT: f32 = 22.0;

/// The rig's defaults, or a harsh variant: a slow tick, a magnitude limit
/// below the axes' and a different slew on every axis.
fn config(harsh: bool) -> Config {
    if harsh {
        Config {
            tick_hz: 1000,
            magnitude_limit_mt: Some(MAGNITUDE_MT),
            slew_mt_per_s: [500.0, 300.0, 700.0],
            ..Config::default()
        }
    } else {
        Config::default()
    }
}

/// One event of a session as the device sees it.
#[derive(Debug, Clone)]
enum Event {
    /// A framed request under a sequence number.
    Request(u16, HostMessage),
    /// A request framed in another protocol version.
    Foreign(u8, u16, HostMessage),
    /// Ticks passing, the host reading whatever the device sends.
    Ticks(u16),
}

/// What a session did, tick by tick and request by request.
struct Played {
    /// Every tick's output.
    outputs: Vec<Output>,
    /// The status after every event.
    statuses: Vec<Status>,
    /// The reply to each request, in order (`None`: unanswered).
    replies: Vec<Option<DeviceMessage>>,
    /// Broken promises, with the tick.
    violations: Vec<String>,
}

/// Reads everything the device queued; returns the reply to `seq`.
fn read_all(dev: &mut Device<CAPACITY>, seq: Option<u16>) -> Option<DeviceMessage> {
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut decoder = frame::Decoder::new();
    let mut reply = None;
    while let Some(n) = dev.pop_tx(&mut wire) {
        for &byte in &wire[..n] {
            if let Some(Ok(f)) = decoder.push::<DeviceMessage>(byte) {
                let f: frame::Frame<DeviceMessage> = f;
                let event = matches!(
                    f.message,
                    DeviceMessage::Telemetry(_) | DeviceMessage::Fault(_)
                );
                if Some(f.seq) == seq && !event {
                    reply = Some(f.message);
                }
            }
        }
    }
    reply
}

/// Plays `events` from tick `start` and checks every tick.
fn play(events: &[Event], start: u64, harsh: bool) -> Played {
    let cfg = config(harsh);
    let mut dev: Device<CAPACITY> = Device::new(cfg, IDENTITY);
    let cfg = *dev.config();
    let dt = 1.0 / f64::from(cfg.tick_hz);
    let mut plants: [Plant; 3] = core::array::from_fn(|i| Plant {
        r: f64::from(cfg.coils[i].r_ohm),
        l: f64::from(cfg.coils[i].l_h),
        i: 0.0,
        dt,
    });
    let step: [f32; 3] = core::array::from_fn(|i| cfg.slew_mt_per_s[i] / cfg.tick_hz as f32);
    let mut played = Played {
        outputs: Vec::new(),
        statuses: Vec::new(),
        replies: Vec::new(),
        violations: Vec::new(),
    };
    let mut now = start;
    let mut measured = [0f32; 3];
    let mut previous = [0f32; 3];
    let mut stopped = false;
    let mut wire = [0u8; MAX_FRAME_LEN];
    for event in events {
        match event {
            Event::Request(seq, message) | Event::Foreign(_, seq, message) => {
                stopped |= matches!(message, HostMessage::EmergencyStop);
                let version = match event {
                    Event::Foreign(version, ..) => *version,
                    _ => helmsman_protocol::PROTOCOL_VERSION,
                };
                let n = frame::encode_versioned(version, *seq, message, &mut wire)
                    .expect("every message fits");
                dev.receive(now, &wire[..n]);
                let reply = read_all(&mut dev, Some(*seq));
                // An emergency stop, of any version and under any number,
                // is executed at once: acked, faulted, zero.
                if matches!(message, HostMessage::EmergencyStop) {
                    let st = dev.status();
                    if reply != Some(DeviceMessage::Ack)
                        || st.state != State::Faulted
                        || st.setpoint_mt != [0.0; 3]
                    {
                        played.violations.push(format!(
                            "before tick {}: {event:?} answered {reply:?}, left {st:?}",
                            now.saturating_add(1)
                        ));
                    }
                }
                played.replies.push(reply);
                // Between ticks the setpoint moves only by the cut of an
                // emergency stop or of a fault latched by the request.
                let b = dev.status().setpoint_mt;
                if b != previous {
                    if !(b == [0.0; 3] && (stopped || dev.fault().is_some())) {
                        played.violations.push(format!(
                            "before tick {}: {message:?} moved the setpoint {previous:?} -> {b:?}",
                            now.saturating_add(1)
                        ));
                    }
                    previous = b;
                }
            }
            Event::Ticks(k) => {
                for _ in 0..*k {
                    now = now.saturating_add(1);
                    let out = dev.tick(now, measured);
                    let b = out.setpoint_mt;
                    let cut = b == [0.0; 3] && (stopped || dev.fault().is_some());
                    for i in 0..3 {
                        if b[i].is_nan() || b[i].abs() > cfg.limits_mt[i] {
                            played
                                .violations
                                .push(format!("tick {now}: axis {i} at {b:?}"));
                        }
                        // Half an ulp of the limit: the rounding of the
                        // f32 sum (limiter.rs).
                        let rounding = cfg.limits_mt[i] * f32::EPSILON;
                        if (b[i] - previous[i]).abs() > step[i] + rounding && !cut {
                            played
                                .violations
                                .push(format!("tick {now}: axis {i} slewed {previous:?} -> {b:?}"));
                        }
                    }
                    let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
                    if harsh && norm > MAGNITUDE_MT * (1.0 + 4.0 * f32::EPSILON) {
                        played
                            .violations
                            .push(format!("tick {now}: |B| {norm} at {b:?}"));
                    }
                    if dev.state() == State::Faulted && (out.drivers_enabled || b != [0.0; 3]) {
                        played
                            .violations
                            .push(format!("tick {now}: faulted but driving {out:?}"));
                    }
                    previous = b;
                    stopped = false;
                    measured = core::array::from_fn(|i| plants[i].step(out.voltage_v[i]));
                    played.outputs.push(out);
                }
                read_all(&mut dev, None);
            }
        }
        played.statuses.push(dev.status());
    }
    played
}

/// Waveforms a gait script would hold: within the limits or at them.
fn valid_waveform() -> impl Strategy<Value = Waveform> {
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

fn waveform() -> impl Strategy<Value = Waveform> {
    prop_oneof![4 => valid_waveform(), 1 => any_waveform()]
}

/// A held field on the sphere of the magnitude limit (within the axes'
/// limits): from one such field to the next, axes that slew at different
/// rates pass outside the sphere unless the limiter holds them back.
fn at_the_magnitude_limit() -> impl Strategy<Value = HostMessage> {
    (0.0f32..std::f32::consts::PI, 0.0f32..std::f32::consts::TAU).prop_map(|(polar, azimuth)| {
        let b = [
            MAGNITUDE_MT * polar.sin() * azimuth.cos(),
            MAGNITUDE_MT * polar.sin() * azimuth.sin(),
            MAGNITUDE_MT * polar.cos(),
        ];
        let limits = Config::default().limits_mt;
        HostMessage::SetWaveforms {
            axes: core::array::from_fn(|i| Waveform::constant(b[i].clamp(-limits[i], limits[i]))),
        }
    })
}

fn segment() -> impl Strategy<Value = Segment> {
    (
        prop_oneof![1u32..3_000, 1u32..300_000],
        prop_oneof![1u16..4, Just(1u16)],
        prop::array::uniform3(waveform()),
    )
        .prop_map(|(duration_us, repeat, axes)| Segment {
            duration_us,
            repeat,
            axes,
        })
}

fn message() -> impl Strategy<Value = HostMessage> {
    prop_oneof![
        1 => Just(HostMessage::Ping),
        2 => prop_oneof![Just(helmsman_protocol::PROTOCOL_VERSION), any::<u8>()]
            .prop_map(|version| HostMessage::Hello { version }),
        4 => prop::array::uniform3(waveform()).prop_map(|axes| HostMessage::SetWaveforms { axes }),
        2 => at_the_magnitude_limit(),
        1 => (0u32..3, 0u16..6, any::<u32>()).prop_map(|(id, segments, checksum)| {
            HostMessage::ProgramBegin { id, segments, checksum }
        }),
        1 => (0u16..6, segment()).prop_map(|(index, segment)| HostMessage::ProgramSegment { index, segment }),
        1 => (0u32..3).prop_map(|id| HostMessage::ProgramCommit { id }),
        3 => (0u32..3, prop::option::of(prop_oneof![0u64..3000, any::<u64>()])).prop_map(|(id, at)| {
            HostMessage::Run { id, start: at.map_or(Start::Now, Start::AtTick) }
        }),
        2 => Just(HostMessage::Stop),
        1 => Just(HostMessage::EmergencyStop),
        2 => Just(HostMessage::ClearFault),
        1 => Just(HostMessage::GetStatus),
        1 => (0u16..1200).prop_map(|rate_hz| HostMessage::Subscribe { rate_hz }),
        1 => Just(HostMessage::Heartbeat),
    ]
}

/// A step of a session as a host writes it.
#[derive(Debug, Clone)]
enum Step {
    /// A request under a given number (repeats and stale ones), or the next.
    Request(Option<u16>, HostMessage),
    /// A whole upload of program `id`, with the right checksum.
    Upload(u32, Vec<Segment>),
    /// Ticks passing.
    Ticks(u16),
    /// `Run` of program `id` this many ticks from now.
    RunIn(u32, u64),
    /// A late copy of the request this many requests back (a host that
    /// retransmitted, or a duplicate on the line): same number, same body.
    Again(usize),
    /// A request from a host of another protocol version.
    Foreign(u8, Option<u16>, HostMessage),
    /// A field on the magnitude limit's sphere held this many ticks, then
    /// another one as long: the move between them is where axes that
    /// slew at different rates would leave the sphere.
    Across(HostMessage, HostMessage, u16),
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        5 => (prop::option::of(0u16..6), message()).prop_map(|(seq, m)| Step::Request(seq, m)),
        2 => (0u32..3, prop::collection::vec(segment(), 1..4)).prop_map(|(id, s)| Step::Upload(id, s)),
        3 => prop_oneof![1u16..50, 1u16..1500].prop_map(Step::Ticks),
        2 => (0u32..3, prop_oneof![0u64..3, 0u64..2000, Just(u64::MAX / 2)])
            .prop_map(|(id, ticks)| Step::RunIn(id, ticks)),
        3 => (1usize..6).prop_map(Step::Again),
        1 => (
            prop_oneof![Just(1u8), Just(3u8), Just(helmsman_protocol::PROTOCOL_VERSION + 1)],
            prop::option::of(0u16..6),
            prop_oneof![
                2 => Just(HostMessage::EmergencyStop),
                1 => message(),
            ],
        )
            .prop_map(|(version, seq, m)| Step::Foreign(version, seq, m)),
        2 => (at_the_magnitude_limit(), at_the_magnitude_limit(), 50u16..400)
            .prop_map(|(a, b, ticks)| Step::Across(a, b, ticks)),
    ]
}

/// The events of `steps`, starting at tick `start`.
fn events(steps: &[Step], start: u64) -> Vec<Event> {
    let mut now = start;
    let mut seq: u16 = 100;
    let mut next = || {
        seq = seq.wrapping_add(1);
        seq
    };
    let mut out = Vec::new();
    for s in steps {
        match s {
            Step::Request(number, m) => {
                out.push(Event::Request(number.unwrap_or_else(&mut next), m.clone()))
            }
            Step::Upload(id, segments) => {
                out.push(Event::Request(
                    next(),
                    HostMessage::ProgramBegin {
                        id: *id,
                        segments: segments.len() as u16,
                        checksum: program_checksum(segments),
                    },
                ));
                for (index, segment) in (0u16..).zip(segments) {
                    out.push(Event::Request(
                        next(),
                        HostMessage::ProgramSegment {
                            index,
                            segment: *segment,
                        },
                    ));
                }
                out.push(Event::Request(
                    next(),
                    HostMessage::ProgramCommit { id: *id },
                ));
            }
            Step::Ticks(k) => {
                now = now.saturating_add(u64::from(*k));
                out.push(Event::Ticks(*k));
            }
            Step::RunIn(id, ticks) => out.push(Event::Request(
                next(),
                HostMessage::Run {
                    id: *id,
                    start: Start::AtTick(now.saturating_add(*ticks)),
                },
            )),
            Step::Across(a, b, ticks) => {
                for m in [a, b] {
                    out.push(Event::Request(next(), m.clone()));
                    now = now.saturating_add(u64::from(*ticks));
                    out.push(Event::Ticks(*ticks));
                }
            }
            Step::Foreign(version, number, m) => out.push(Event::Foreign(
                *version,
                number.unwrap_or_else(&mut next),
                m.clone(),
            )),
            Step::Again(back) => {
                let sent: Vec<&Event> = out
                    .iter()
                    .filter(|e| matches!(e, Event::Request(..) | Event::Foreign(..)))
                    .collect();
                if let Some(&earlier) = sent.len().checked_sub(*back).map(|i| &sent[i]) {
                    out.push(earlier.clone());
                }
            }
        }
    }
    out
}

/// Whether the protocol lets this refusal change something.
fn refusal_may_act(message: &HostMessage, reason: &NackReason) -> bool {
    matches!(message, HostMessage::Stop | HostMessage::EmergencyStop)
        || matches!(
            reason,
            NackReason::IncompleteProgram { .. } | NackReason::ChecksumMismatch { .. }
        )
}

proptest! {
    #![proptest_config(proptest_config(2000))]

    #[test]
    fn every_tick_keeps_the_limits_and_a_refusal_changes_nothing(
        steps in prop::collection::vec(step(), 1..30),
        near_the_end in any::<bool>(),
        harsh in any::<bool>(),
    ) {
        let start = if near_the_end { u64::MAX - 20_000 } else { 0 };
        let events = events(&steps, start);
        let played = play(&events, start, harsh);
        prop_assert!(played.violations.is_empty(), "{:#?}", played.violations);

        let requests = events.iter().enumerate().filter_map(|(k, e)| match e {
            Event::Request(seq, m) | Event::Foreign(_, seq, m) => Some((k, *seq, m)),
            Event::Ticks(_) => None,
        });
        for ((k, seq, message), reply) in requests.zip(&played.replies) {
            let Some(DeviceMessage::Nack(reason)) = reply else { continue };
            if refusal_may_act(message, reason) {
                continue;
            }
            // Under the same number and version, a message that does
            // nothing but feed the link watchdog as the refused one did: a
            // Heartbeat for a command, a Ping for a request that only asks
            // (neither feeds it) and for a frame of another version (which
            // stays outside the replay window and feeds nothing).
            let mut instead = events.clone();
            instead[k] = match &events[k] {
                Event::Foreign(version, ..) => Event::Foreign(*version, seq, HostMessage::Ping),
                _ if message.feeds_watchdog() => Event::Request(seq, HostMessage::Heartbeat),
                _ => Event::Request(seq, HostMessage::Ping),
            };
            let pinged = play(&instead, start, harsh);
            let tick = played.outputs.iter().zip(&pinged.outputs).position(|(a, b)| a != b);
            let after = played.statuses.iter().zip(&pinged.statuses).position(|(a, b)| a != b);
            prop_assert!(
                tick.is_none() && after.is_none(),
                "refused {:?} (seq {}, {:?}) at event {} changed the output from tick {:?} or the status after event {:?}:\n{:?}\nagainst\n{:?}",
                message, seq, reason, k, tick, after,
                after.map(|i| &played.statuses[i]), after.map(|i| &pinged.statuses[i])
            );
        }
    }
}
