//! Fuzzing the protocol engine with proptest (the cargo-fuzz target
//! `fuzz/fuzz_targets/device_engine.rs` does the same, longer): random
//! bytes, and well-framed messages with arbitrary field values, interleaved
//! with ticks. The device never panics, its field setpoint stays finite and
//! within every axis limit on every tick, its voltages stay finite, and its
//! transmit queue stays bounded however little the host reads.
//!
//! `PROPTEST_CASES=100000 cargo test -p helmsman-firmware --test fuzz_engine`
//! runs longer.

mod common;

use common::{any_waveform as waveform, proptest_config as config, IDENTITY};
use helmsman_firmware::{Config, Device};
use helmsman_protocol::frame;
use helmsman_protocol::{HostMessage, Segment, Start, State, MAX_FRAME_LEN};
use proptest::prelude::*;

fn message() -> impl Strategy<Value = HostMessage> {
    let small = || 0u32..4;
    prop_oneof![
        Just(HostMessage::Ping),
        any::<u8>().prop_map(|version| HostMessage::Hello { version }),
        prop::array::uniform3(waveform()).prop_map(|axes| HostMessage::SetWaveforms { axes }),
        (small(), prop_oneof![0u16..4, any::<u16>()], any::<u32>()).prop_map(
            |(id, segments, checksum)| HostMessage::ProgramBegin {
                id,
                segments,
                checksum
            }
        ),
        (
            0u16..4,
            prop_oneof![1u32..100_000, any::<u32>()],
            prop_oneof![1u16..3, any::<u16>()],
            prop::array::uniform3(waveform())
        )
            .prop_map(|(index, duration_us, repeat, axes)| {
                HostMessage::ProgramSegment {
                    index,
                    segment: Segment {
                        duration_us,
                        repeat,
                        axes,
                    },
                }
            }),
        small().prop_map(|id| HostMessage::ProgramCommit { id }),
        (small(), prop::option::of(any::<u64>())).prop_map(|(id, at)| HostMessage::Run {
            id,
            start: at.map_or(Start::Now, Start::AtTick)
        }),
        Just(HostMessage::Stop),
        Just(HostMessage::EmergencyStop),
        Just(HostMessage::ClearFault),
        Just(HostMessage::GetStatus),
        any::<u16>().prop_map(|rate_hz| HostMessage::Subscribe { rate_hz }),
        Just(HostMessage::Heartbeat),
    ]
}

/// One step of a session: bytes on the line, a framed message, or ticks.
#[derive(Debug, Clone)]
enum Step {
    Bytes(Vec<u8>),
    Message(u16, HostMessage),
    Ticks(u16),
    /// The host reads whatever is queued.
    Read,
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..300).prop_map(Step::Bytes),
        4 => (0u16..6, message()).prop_map(|(s, m)| Step::Message(s, m)),
        2 => (1u16..400).prop_map(Step::Ticks),
        1 => Just(Step::Read),
    ]
}

proptest! {
    #![proptest_config(config(6_000))]

    #[test]
    fn no_input_breaks_a_limit_or_the_device(steps in prop::collection::vec(step(), 1..40)) {
        let cfg = Config { tick_hz: 1000, ..Config::default() };
        let limits = cfg.limits_mt;
        let mut dev: Device<4> = Device::new(cfg, IDENTITY);
        let mut now = 0u64;
        let mut measured = [0f32; 3];
        let mut wire = [0u8; MAX_FRAME_LEN];
        for s in steps {
            match s {
                Step::Bytes(b) => dev.receive(now, &b),
                Step::Message(seq, m) => {
                    let n = frame::encode(seq, &m, &mut wire).expect("every message fits");
                    dev.receive(now, &wire[..n]);
                }
                Step::Ticks(k) => {
                    for _ in 0..k {
                        now += 1;
                        let out = dev.tick(now, measured);
                        for (i, (&b, &limit)) in out.setpoint_mt.iter().zip(&limits).enumerate() {
                            prop_assert!(b.is_finite() && b.abs() <= limit + 1e-4,
                                "axis {} setpoint {} at tick {}", i, b, now);
                            prop_assert!(out.voltage_v[i].is_finite());
                            prop_assert!(out.current_ref_a[i].is_finite());
                        }
                        // Drivers off means no drive at all, and a
                        // latched fault means drivers off, except for the
                        // link-loss ramp (reported as ramping down).
                        if !out.drivers_enabled {
                            prop_assert!(out.voltage_v == [0.0; 3], "tick {}: {:?}", now, out);
                        }
                        let st = dev.status();
                        if st.state == State::Faulted {
                            prop_assert!(st.fault.is_some());
                            prop_assert!(!out.drivers_enabled && out.setpoint_mt == [0.0; 3],
                                "tick {}: faulted but {:?}", now, out);
                        }
                        if st.fault.is_some() {
                            prop_assert!(matches!(st.state, State::Faulted | State::RampingDown));
                        }
                        measured = out.current_ref_a;
                    }
                }
                Step::Read => {
                    let mut queued = 0usize;
                    while dev.pop_tx(&mut wire).is_some() {
                        queued += 1;
                        prop_assert!(queued < 10_000, "the transmit queue never empties");
                    }
                }
            }
        }
        // Whatever was left unread is bounded by the outbox, not the input.
        let mut left = 0;
        while dev.pop_tx(&mut wire).is_some() {
            left += 1;
            prop_assert!(left < 10_000);
        }
    }
}
