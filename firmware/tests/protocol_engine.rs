//! The protocol engine fed good frames, garbage, duplicates, other
//! versions, and uploads out of order, incomplete or corrupt.

mod common;

use common::Rig;
use helmsman_firmware::{CoilParams, Config};
use helmsman_protocol::frame::{self, encode_versioned, CRC_LEN, HEADER_LEN};
use helmsman_protocol::segment::{program_checksum, CRC32};
use helmsman_protocol::{
    DeviceMessage as D, Field, HostMessage as H, NackReason, Segment, Start, State, Waveform,
    MAX_FRAME_LEN, PROTOCOL_VERSION,
};

fn seg(duration_us: u32, x: Waveform) -> Segment {
    Segment {
        duration_us,
        repeat: 1,
        axes: [x, Waveform::ZERO, Waveform::ZERO],
    }
}

fn upload(rig: &mut Rig, id: u32, program: &[Segment]) -> D {
    let begin = H::ProgramBegin {
        id,
        segments: program.len() as u16,
        checksum: program_checksum(program),
    };
    assert_eq!(rig.ask(&begin), D::Ack);
    for (i, s) in program.iter().enumerate() {
        assert_eq!(
            rig.ask(&H::ProgramSegment {
                index: i as u16,
                segment: *s
            }),
            D::Ack
        );
    }
    rig.ask(&H::ProgramCommit { id })
}

#[test]
fn power_on_is_idle_with_zero_output() {
    let mut rig = Rig::new(Config::default());
    let st = rig.dev.status();
    assert_eq!(st.state, State::Idle);
    assert_eq!(st.fault, None);
    for _ in 0..100 {
        let out = rig.tick();
        assert_eq!(out.setpoint_mt, [0.0; 3]);
        assert_eq!(out.voltage_v, [0.0; 3]);
    }
}

/// `Info` reports each axis's configured coil constant, after the
/// configuration is sanitized (a constant out of range is replaced by the
/// reference one, and the device must report the value it uses).
#[test]
fn info_reports_the_coil_constants_in_force() {
    let mut config = Config::default();
    config.coils[0].mt_per_a = 1.5;
    config.coils[1].mt_per_a = 0.75;
    config.coils[2].mt_per_a = f32::NAN;
    let mut rig = Rig::new(config);
    match rig.ask(&H::Hello {
        version: PROTOCOL_VERSION,
    }) {
        D::Info(info) => assert_eq!(
            info.field_per_current_mt_per_a,
            [1.5, 0.75, CoilParams::REFERENCE.mt_per_a]
        ),
        other => panic!("{other:?}"),
    }
}

#[test]
fn hello_answers_info_and_versions_are_checked() {
    let mut rig = Rig::new(Config::default());
    match rig.ask(&H::Hello {
        version: PROTOCOL_VERSION,
    }) {
        D::Info(info) => {
            assert_eq!(info.firmware.as_str(), "helmsman-test");
            assert_eq!(info.tick_hz, 10_000);
            assert_eq!(info.program_capacity, 64);
            assert_eq!(info.limits_mt, [30.0, 25.0, 15.0]);
            assert_eq!(info.watchdog_ms, 500);
            assert_eq!(info.field_per_current_mt_per_a, [2.0; 3]);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        rig.ask(&H::Hello { version: 9 }),
        D::Nack(NackReason::VersionMismatch {
            device: PROTOCOL_VERSION
        })
    );
    // A frame of another version is answered with its own seq.
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = encode_versioned(PROTOCOL_VERSION + 1, 4242, &H::Ping, &mut buf).unwrap();
    rig.dev.receive(0, &buf[..n]);
    let f = rig.drain();
    assert_eq!(f.len(), 1);
    assert_eq!(f[0].seq, 4242);
    assert_eq!(
        f[0].message,
        D::Nack(NackReason::VersionMismatch {
            device: PROTOCOL_VERSION
        })
    );
}

/// A raw frame with a valid CRC around an arbitrary payload.
fn raw_frame(seq: u16, payload: &[u8]) -> Vec<u8> {
    let mut raw = vec![PROTOCOL_VERSION];
    raw.extend_from_slice(&seq.to_le_bytes());
    raw.extend_from_slice(payload);
    let crc = CRC32.checksum(&raw);
    raw.extend_from_slice(&crc.to_le_bytes());
    assert!(raw.len() >= HEADER_LEN + 1 + CRC_LEN);
    let mut out = vec![0u8; MAX_FRAME_LEN];
    let n = cobs::encode(&raw, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

#[test]
fn unknown_messages_are_nacked_and_damaged_frames_dropped() {
    let mut rig = Rig::new(Config::default());
    rig.dev.receive(0, &raw_frame(77, &[0xEE, 1, 2]));
    let f = rig.drain();
    assert_eq!(f.len(), 1);
    assert_eq!(
        (f[0].seq, &f[0].message),
        (77, &D::Nack(NackReason::UnknownMessage))
    );

    // Flip one bit of a good frame: the CRC fails, nothing is answered.
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(5, &H::Ping, &mut buf).unwrap();
    for bit in 0..8 {
        let mut bad = buf[..n].to_vec();
        bad[2] ^= 1 << bit;
        if bad[2] == 0 {
            continue;
        }
        rig.dev.receive(0, &bad);
        rig.dev.receive(0, &[0]);
    }
    assert!(rig.drain().is_empty());
}

#[test]
fn a_known_kind_that_does_not_decode_is_nacked_as_malformed_and_changes_nothing() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(
        rig.ask(&H::SetWaveforms {
            axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
        }),
        D::Ack
    );
    // 10 mT at 500 mT/s: 200 ticks of slew at 10 kHz.
    rig.run(300);
    let before = rig.dev.status();
    // A Hello without its version, a Ping with a byte left over, a
    // SetWaveforms cut after its first waveform's shape, a Run whose start
    // kind does not exist.
    let malformed: [&[u8]; 4] = [&[0], &[1, 0], &[2, 0, 0], &[6, 7, 9]];
    for (seq, payload) in (200u16..).zip(malformed) {
        rig.dev.receive(rig.now, &raw_frame(seq, payload));
        let f = rig.drain();
        assert_eq!(f.len(), 1, "{payload:02x?}");
        assert_eq!(
            (f[0].seq, &f[0].message),
            (seq, &D::Nack(NackReason::MalformedMessage)),
            "{payload:02x?}"
        );
    }
    rig.run(10);
    let after = rig.dev.status();
    assert_eq!(after.state, State::Holding);
    assert_eq!(after.setpoint_mt, before.setpoint_mt);
    assert_eq!(after.setpoint_mt[0], 10.0);
    // Not executed, so not in the replay window: a request may reuse the
    // number and is executed.
    rig.send_seq(200, &H::Stop);
    let f = rig.drain();
    assert_eq!((f[0].seq, &f[0].message), (200, &D::Ack));
    rig.run(1);
    assert_eq!(rig.dev.status().state, State::RampingDown);
}

#[test]
fn clear_fault_with_no_fault_latched_changes_nothing() {
    let mut rig = Rig::new(Config::default());
    let hold = H::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    };
    assert_eq!(rig.ask(&hold), D::Ack);
    rig.run(200);
    assert_eq!(rig.last.setpoint_mt, [10.0, 0.0, 0.0]);
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    for _ in 0..1_000 {
        rig.tick();
        assert_eq!(rig.last.setpoint_mt, [10.0, 0.0, 0.0]);
        assert!(rig.last.drivers_enabled);
    }
    assert_eq!(rig.dev.status().state, State::Holding);
    // A program plays on through it too.
    let program = [seg(200_000, Waveform::constant(5.0))];
    assert_eq!(upload(&mut rig, 4, &program), D::Ack);
    assert_eq!(
        rig.ask(&H::Run {
            id: 4,
            start: Start::Now
        }),
        D::Ack
    );
    rig.run(100);
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    rig.run(10);
    let st = rig.dev.status();
    assert_eq!((st.state, st.segment), (State::Running, Some(0)));
    // And idle stays idle.
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    rig.run(10);
    assert_eq!(rig.dev.status().state, State::Idle);
    assert!(!rig.last.drivers_enabled);
}

#[test]
fn the_replay_window_holds_refusals_but_not_frames_it_could_not_execute() {
    let mut rig = Rig::new(Config::default());
    // A refused Run enters the window: its repeat gets the same Nack
    // after the program has arrived, and does not run it.
    rig.send_seq(
        50,
        &H::Run {
            id: 9,
            start: Start::Now,
        },
    );
    let f = rig.drain();
    assert_eq!(f[0].message, D::Nack(NackReason::NoProgram { id: 9 }));
    rig.seq = 50;
    let program = [seg(200_000, Waveform::constant(5.0))];
    assert_eq!(upload(&mut rig, 9, &program), D::Ack);
    rig.send_seq(
        50,
        &H::Run {
            id: 9,
            start: Start::Now,
        },
    );
    let f = rig.drain();
    assert_eq!(f[0].message, D::Nack(NackReason::NoProgram { id: 9 }));
    rig.run(10);
    assert_eq!(rig.dev.status().state, State::Idle);

    // A frame of another version does not enter it: the same number on a
    // request of this version is executed.
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = encode_versioned(PROTOCOL_VERSION + 1, 60, &H::GetStatus, &mut wire).unwrap();
    rig.dev.receive(rig.now, &wire[..n]);
    let f = rig.drain();
    assert!(matches!(
        f[0].message,
        D::Nack(NackReason::VersionMismatch { .. })
    ));
    rig.send_seq(60, &H::Ping);
    assert_eq!(rig.drain()[0].message, D::Ack);

    // Hello is executed whatever its number, and empties the window: a
    // Ping at 70, a Hello at 70 (Info, not the Ping's Ack), then the
    // Ping's number 60 again is executed, not replayed.
    rig.send_seq(70, &H::GetStatus);
    assert!(matches!(rig.drain()[0].message, D::Status(_)));
    rig.send_seq(
        70,
        &H::Hello {
            version: PROTOCOL_VERSION,
        },
    );
    assert!(matches!(rig.drain()[0].message, D::Info(_)));
    rig.send_seq(60, &H::GetStatus);
    assert!(matches!(rig.drain()[0].message, D::Status(_)));
    // The Hello itself is in the window after it: a GetStatus reusing
    // its number gets Info again.
    rig.send_seq(70, &H::GetStatus);
    assert!(matches!(rig.drain()[0].message, D::Info(_)));
}

#[test]
fn a_refused_hello_leaves_the_window_as_it_was() {
    let mut rig = Rig::new(Config::default());
    let hold = H::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    };
    rig.send_seq(1, &hold);
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(300);
    rig.send_seq(2, &H::Stop);
    rig.drain();
    rig.run(300);
    assert_eq!(rig.dev.status().state, State::Idle);
    // A Hello of another version is refused, and does not empty the
    // window: a late copy of the SetWaveforms is answered from it, not
    // executed again (the field stays off after the Stop).
    rig.send_seq(
        3,
        &H::Hello {
            version: PROTOCOL_VERSION + 1,
        },
    );
    assert_eq!(
        rig.drain()[0].message,
        D::Nack(NackReason::VersionMismatch {
            device: PROTOCOL_VERSION
        })
    );
    rig.send_seq(1, &hold);
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(300);
    assert_eq!(rig.dev.status().state, State::Idle);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    // A refused Hello is still executed when its number is recorded: it
    // is answered with its own refusal, not the Stop's Ack, and does not
    // replace the Stop's record.
    rig.send_seq(
        2,
        &H::Hello {
            version: PROTOCOL_VERSION + 1,
        },
    );
    assert!(matches!(
        rig.drain()[0].message,
        D::Nack(NackReason::VersionMismatch { .. })
    ));
    rig.send_seq(2, &H::GetStatus);
    assert_eq!(rig.drain()[0].message, D::Ack);
}

#[test]
fn garbage_never_panics_and_the_link_recovers() {
    let mut rig = Rig::new(Config::default());
    // A deterministic pseudo-random byte stream, with zeros sprinkled in.
    let mut x: u32 = 0x1234_5678;
    let mut junk = Vec::new();
    for _ in 0..50_000 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        junk.push(if x % 61 == 0 { 0 } else { x as u8 });
    }
    for chunk in junk.chunks(97) {
        rig.dev.receive(rig.now, chunk);
        rig.tick();
    }
    assert_eq!(rig.dev.status().state, State::Idle);
    rig.dev.receive(rig.now, &[0]);
    rig.drain();
    assert_eq!(rig.ask(&H::Ping), D::Ack);
}

#[test]
fn a_repeated_frame_is_answered_again_but_not_executed_twice() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(
        upload(&mut rig, 1, &[seg(100_000, Waveform::constant(1.0))]),
        D::Ack
    );
    let run = H::Run {
        id: 1,
        start: Start::Now,
    };
    let seq = rig.send(&run);
    rig.send_seq(seq, &run);
    let f = rig.drain();
    assert_eq!(f.len(), 2);
    assert!(f.iter().all(|f| f.seq == seq && f.message == D::Ack));
    // Executing it again would have been refused as busy, as a new frame is.
    assert_eq!(rig.ask(&run), D::Nack(NackReason::Busy));
    // The rule is the sequence number alone: a different message under
    // the last executed number is taken for a retransmission too.
    let busy_seq = rig.seq;
    let hold = H::SetWaveforms {
        axes: [Waveform::constant(2.0), Waveform::ZERO, Waveform::ZERO],
    };
    rig.send_seq(busy_seq, &hold);
    assert_eq!(rig.drain()[0].message, D::Nack(NackReason::Busy));
    rig.tick();
    assert_eq!(rig.dev.status().state, State::Running);
    // Except a stop, which is executed whatever its number (see
    // `stops_are_executed_under_a_repeated_number`).
    rig.send_seq(busy_seq, &H::Stop);
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(10);
    assert_eq!(rig.dev.status().state, State::Idle);
}

#[test]
fn a_late_copy_of_a_recent_frame_is_answered_but_not_executed() {
    use helmsman_firmware::device::RECENT_FRAMES;
    let mut rig = Rig::new(Config::default());
    let set = |mt: f32| H::SetWaveforms {
        axes: [Waveform::constant(mt), Waveform::ZERO, Waveform::ZERO],
    };
    let first = rig.send(&set(1.0));
    rig.send(&set(2.0));
    rig.drain();
    // A copy of the first command arrives after the second: it is
    // answered with the first's reply and the output stays at 2 mT.
    rig.send_seq(first, &set(1.0));
    let f = rig.drain();
    assert_eq!((f.len(), f[0].seq, &f[0].message), (1, first, &D::Ack));
    for _ in 0..200 {
        rig.tick();
    }
    assert_eq!(rig.last.setpoint_mt[0], 2.0, "the late copy was executed");
    // Only the last RECENT_FRAMES are remembered: an older number is new.
    for _ in 0..RECENT_FRAMES {
        rig.send(&H::Ping);
    }
    rig.send_seq(first, &set(3.0));
    rig.drain();
    for _ in 0..200 {
        rig.tick();
    }
    assert_eq!(rig.last.setpoint_mt[0], 3.0);
    // Hello starts a session: numbers from before it are forgotten, so a
    // host counting from 1 again is not taken for a repeat.
    rig.seq = 0;
    assert!(matches!(
        rig.ask(&H::Hello {
            version: PROTOCOL_VERSION
        }),
        D::Info(_)
    ));
    rig.send(&set(4.0));
    rig.drain();
    for _ in 0..200 {
        rig.tick();
    }
    assert_eq!(rig.last.setpoint_mt[0], 4.0);
}

#[test]
fn uploads_out_of_order_and_resent_commit() {
    let mut rig = Rig::new(Config::default());
    let p = [
        seg(1_000, Waveform::constant(1.0)),
        seg(2_000, Waveform::constant(2.0)),
        seg(3_000, Waveform::constant(3.0)),
    ];
    rig.ask(&H::ProgramBegin {
        id: 9,
        segments: 3,
        checksum: program_checksum(&p),
    });
    for i in [2usize, 1, 1, 0] {
        assert_eq!(
            rig.ask(&H::ProgramSegment {
                index: i as u16,
                segment: p[i]
            }),
            D::Ack
        );
    }
    assert_eq!(rig.ask(&H::ProgramCommit { id: 9 }), D::Ack);
    assert_eq!(rig.dev.status().program, Some(9));
}

#[test]
fn missing_or_corrupt_programs_never_run() {
    let mut rig = Rig::new(Config::default());
    let p = [
        seg(1_000, Waveform::constant(1.0)),
        seg(2_000, Waveform::constant(2.0)),
    ];
    // Segments and commits without a begin.
    assert_eq!(
        rig.ask(&H::ProgramSegment {
            index: 0,
            segment: p[0]
        }),
        D::Nack(NackReason::BadSequence)
    );
    assert_eq!(
        rig.ask(&H::ProgramCommit { id: 3 }),
        D::Nack(NackReason::BadSequence)
    );
    // Missing segment.
    rig.ask(&H::ProgramBegin {
        id: 3,
        segments: 2,
        checksum: program_checksum(&p),
    });
    rig.ask(&H::ProgramSegment {
        index: 1,
        segment: p[1],
    });
    assert_eq!(
        rig.ask(&H::ProgramSegment {
            index: 2,
            segment: p[1]
        }),
        D::Nack(NackReason::BadSequence)
    );
    assert_eq!(
        rig.ask(&H::ProgramCommit { id: 3 }),
        D::Nack(NackReason::IncompleteProgram { missing: 0 })
    );
    assert_eq!(
        rig.ask(&H::Run {
            id: 3,
            start: Start::Now
        }),
        D::Nack(NackReason::NoProgram { id: 3 })
    );
    // The failed commit discarded the upload.
    assert_eq!(
        rig.ask(&H::ProgramSegment {
            index: 0,
            segment: p[0]
        }),
        D::Nack(NackReason::BadSequence)
    );
    // Corrupt: a segment other than the one the checksum covers.
    rig.ask(&H::ProgramBegin {
        id: 3,
        segments: 2,
        checksum: program_checksum(&p),
    });
    rig.ask(&H::ProgramSegment {
        index: 1,
        segment: p[1],
    });
    rig.ask(&H::ProgramSegment {
        index: 0,
        segment: seg(1_000, Waveform::constant(1.5)),
    });
    assert!(matches!(
        rig.ask(&H::ProgramCommit { id: 3 }),
        D::Nack(NackReason::ChecksumMismatch { .. })
    ));
    assert_eq!(
        rig.ask(&H::Run {
            id: 3,
            start: Start::Now
        }),
        D::Nack(NackReason::NoProgram { id: 3 })
    );
    // Too large, zero segments.
    assert_eq!(
        rig.ask(&H::ProgramBegin {
            id: 4,
            segments: 65,
            checksum: 0
        }),
        D::Nack(NackReason::ProgramTooLarge { capacity: 64 })
    );
    assert_eq!(
        rig.ask(&H::ProgramBegin {
            id: 4,
            segments: 0,
            checksum: 0
        }),
        D::Nack(NackReason::InvalidValue {
            field: Field::SegmentCount,
            axis: None
        })
    );
    rig.run(10);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
}

#[test]
fn uploads_while_a_program_runs_are_busy() {
    let mut rig = Rig::new(Config::default());
    let p = [seg(1_000_000, Waveform::constant(1.0))];
    upload(&mut rig, 1, &p);
    rig.ask(&H::Run {
        id: 1,
        start: Start::Now,
    });
    rig.tick();
    assert_eq!(
        rig.ask(&H::ProgramBegin {
            id: 2,
            segments: 1,
            checksum: 0
        }),
        D::Nack(NackReason::Busy)
    );
}

#[test]
fn out_of_limit_requests_are_refused_and_change_nothing() {
    let mut rig = Rig::new(Config {
        magnitude_limit_mt: Some(28.0),
        ..Config::default()
    });
    let good = [Waveform::constant(5.0), Waveform::ZERO, Waveform::ZERO];
    assert_eq!(rig.ask(&H::SetWaveforms { axes: good }), D::Ack);
    rig.run(2_000);
    let before = rig.dev.status();
    let refused = [
        [Waveform::constant(31.0), Waveform::ZERO, Waveform::ZERO],
        [
            Waveform::ZERO,
            Waveform::sine(10.0, 20.0, 0.0),
            Waveform::ZERO,
        ],
        [
            Waveform::constant(20.0),
            Waveform::constant(20.0),
            Waveform::ZERO,
        ],
        [Waveform::constant(f32::NAN), Waveform::ZERO, Waveform::ZERO],
    ];
    let mut reasons = Vec::new();
    for axes in refused {
        match rig.ask(&H::SetWaveforms { axes }) {
            D::Nack(r) => reasons.push(r),
            other => panic!("{other:?}"),
        }
    }
    assert!(matches!(reasons[0], NackReason::LimitExceeded { .. }));
    assert!(matches!(reasons[1], NackReason::SlewExceeded { .. }));
    assert!(matches!(reasons[2], NackReason::MagnitudeExceeded { .. }));
    assert!(matches!(
        reasons[3],
        NackReason::InvalidValue {
            field: Field::Offset,
            ..
        }
    ));
    rig.run(2_000);
    let after = rig.dev.status();
    assert_eq!(after.state, before.state);
    assert_eq!(after.setpoint_mt, [5.0, 0.0, 0.0]);
    // A refused segment is not stored either.
    rig.ask(&H::ProgramBegin {
        id: 1,
        segments: 1,
        checksum: 0,
    });
    assert!(matches!(
        rig.ask(&H::ProgramSegment {
            index: 0,
            segment: seg(1_000, Waveform::constant(-30.5))
        }),
        D::Nack(NackReason::LimitExceeded { .. })
    ));
    assert_eq!(
        rig.ask(&H::ProgramCommit { id: 1 }),
        D::Nack(NackReason::IncompleteProgram { missing: 0 })
    );
}

#[test]
fn subscribe_sends_telemetry_after_replies_with_an_event_counter() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(
        rig.ask(&H::Subscribe { rate_hz: 2_000 }),
        D::Nack(NackReason::InvalidValue {
            field: Field::TelemetryRate,
            axis: None
        })
    );
    assert_eq!(rig.ask(&H::Subscribe { rate_hz: 100 }), D::Ack);
    let mut seqs = Vec::new();
    // Samples fall on ticks 100, 200, ... after subscribing on tick 0.
    rig.tick();
    for _ in 0..10 {
        rig.run(100);
        for f in rig.drain() {
            match f.message {
                D::Telemetry(t) => {
                    seqs.push(f.seq);
                    assert_eq!(t.state, State::Idle);
                }
                other => panic!("{other:?}"),
            }
        }
    }
    assert_eq!(seqs, (0..10).collect::<Vec<u16>>());
    // Unread telemetry does not pile up, and replies go first.
    rig.run(1_000);
    let seq = rig.send(&H::Ping);
    let f = rig.drain();
    assert_eq!(f.len(), 2);
    assert_eq!((f[0].seq, &f[0].message), (seq, &D::Ack));
    assert!(matches!(f[1].message, D::Telemetry(_)));
    assert!(f[1].seq > 10, "dropped samples show as a gap");
    assert_eq!(rig.ask(&H::Subscribe { rate_hz: 0 }), D::Ack);
    rig.run(1_000);
    assert!(rig.drain().is_empty());
}

#[test]
fn run_at_a_tick_waits_and_past_ticks_are_refused() {
    let mut rig = Rig::new(Config::default());
    upload(&mut rig, 5, &[seg(10_000, Waveform::constant(2.0))]);
    rig.run(100);
    assert_eq!(
        rig.ask(&H::Run {
            id: 5,
            start: Start::AtTick(50)
        }),
        D::Nack(NackReason::BadSequence)
    );
    assert_eq!(
        rig.ask(&H::Run {
            id: 5,
            start: Start::AtTick(300)
        }),
        D::Ack
    );
    while rig.now < 300 {
        rig.tick();
        assert_eq!(rig.dev.status().state, State::Armed);
        assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    }
    rig.tick();
    assert_eq!(rig.dev.status().state, State::Running);
    assert_eq!(rig.dev.status().segment, Some(0));
    assert!(rig.last.setpoint_mt[0] > 0.0);
}

#[test]
fn the_edges_of_the_telemetry_rate_and_the_start_tick() {
    let mut rig = Rig::new(Config::default());
    // The fastest rate accepted is 1000 Hz: a sample every 10 ticks at 10 kHz.
    assert_eq!(rig.ask(&H::Subscribe { rate_hz: 1_000 }), D::Ack);
    assert_eq!(
        rig.ask(&H::Subscribe { rate_hz: 1_001 }),
        D::Nack(NackReason::InvalidValue {
            field: Field::TelemetryRate,
            axis: None
        })
    );
    // Read after every tick: unread telemetry keeps only the last sample.
    let mut ticks = Vec::new();
    for _ in 0..101 {
        rig.tick();
        for f in rig.drain() {
            if let D::Telemetry(t) = f.message {
                ticks.push(t.tick);
            }
        }
    }
    assert_eq!(ticks, (1..=10).map(|k| k * 10).collect::<Vec<u64>>());
    assert_eq!(rig.ask(&H::Subscribe { rate_hz: 0 }), D::Ack);
    // A start on the current tick is not in the past.
    upload(&mut rig, 5, &[seg(10_000, Waveform::constant(2.0))]);
    let now = rig.now;
    assert_eq!(
        rig.ask(&H::Run {
            id: 5,
            start: Start::AtTick(now)
        }),
        D::Ack
    );
    rig.tick();
    assert_eq!(rig.dev.status().state, State::Running);
}

#[test]
fn replies_the_host_does_not_read_are_counted_as_dropped() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.dev.dropped_frames(), 0);
    for _ in 0..200 {
        rig.send(&H::Ping);
    }
    let dropped = rig.dev.dropped_frames();
    let kept = rig.drain().len() as u32;
    assert!(dropped > 1, "{dropped}");
    assert_eq!(dropped + kept, 200);
}

/// An emergency stop is executed from a host of any version: its frame is
/// the same lone byte in every version, and a device that refused it would
/// leave the field on for a host (an old stop button) that only speaks
/// another version. Every other frame of another version is still refused
/// and changes nothing.
#[test]
fn an_emergency_stop_of_another_version_is_executed() {
    for version in [1, 3, PROTOCOL_VERSION + 1] {
        let mut rig = Rig::new(Config::default());
        let hold = H::SetWaveforms {
            axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
        };
        assert_eq!(rig.ask(&hold), D::Ack);
        rig.run(300);
        let mut wire = [0u8; MAX_FRAME_LEN];
        for refused in [H::Ping, H::Stop, H::ClearFault, hold] {
            let n = encode_versioned(version, 70, &refused, &mut wire).unwrap();
            rig.dev.receive(rig.now, &wire[..n]);
            assert_eq!(
                rig.drain()[0].message,
                D::Nack(NackReason::VersionMismatch {
                    device: PROTOCOL_VERSION
                }),
                "{refused:?} of version {version}"
            );
        }
        assert_eq!(rig.dev.status().state, State::Holding);
        let held = rig.dev.status().setpoint_mt;

        // Queued replies first, then the stop: its Ack overtakes them.
        rig.send(&H::GetStatus);
        let n = encode_versioned(version, 71, &H::EmergencyStop, &mut wire).unwrap();
        rig.dev.receive(rig.now, &wire[..n]);
        let replies = rig.drain();
        assert_eq!((replies[0].seq, &replies[0].message), (71, &D::Ack));
        let D::Status(before) = &replies[1].message else {
            panic!("{replies:?}")
        };
        assert_eq!(
            before.setpoint_mt, held,
            "the status was taken before the stop"
        );
        let status = rig.dev.status();
        assert_eq!(status.state, State::Faulted, "version {version}");
        assert_eq!(status.setpoint_mt, [0.0; 3]);
        let out = rig.tick();
        assert!(!out.drivers_enabled && out.voltage_v == [0.0; 3], "{out:?}");
        // Latched as every emergency stop: ClearFault of this version only.
        let n = encode_versioned(version, 72, &H::ClearFault, &mut wire).unwrap();
        rig.dev.receive(rig.now, &wire[..n]);
        rig.drain();
        assert_eq!(rig.dev.status().state, State::Faulted);
        assert_eq!(rig.ask(&H::ClearFault), D::Ack);
        assert_eq!(rig.dev.status().state, State::Idle);
    }
}
