//! Golden frames: every message kind, encoded byte by byte.
//!
//! The bytes live in `docs/protocol.md` (the specification), not here: the
//! tests read that document, so a change to the wire format fails until the
//! document is updated too. `print_examples` (ignored) prints the sections.

use helmsman_protocol::frame::{self, Decoder, FrameError, MAX_RAW_LEN};
use helmsman_protocol::message::*;
use helmsman_protocol::segment::CRC32;
use helmsman_protocol::*;

/// One documented example.
enum Example {
    Host(u16, HostMessage),
    Device(u16, DeviceMessage),
}

impl Example {
    fn encode(&self) -> Vec<u8> {
        let mut out = [0u8; MAX_FRAME_LEN];
        let n = match self {
            Example::Host(seq, m) => frame::encode(*seq, m, &mut out),
            Example::Device(seq, m) => frame::encode(*seq, m, &mut out),
        }
        .unwrap();
        out[..n].to_vec()
    }

    /// Feeds `wire` to a fresh decoder of this example's direction and returns
    /// the results, one per delimited frame.
    fn decode_matches(&self, wire: &[u8]) -> Vec<Result<bool, FrameError>> {
        let mut d = Decoder::new();
        let mut out = Vec::new();
        for &b in wire {
            match self {
                Example::Host(seq, m) => {
                    if let Some(r) = d.push::<HostMessage>(b) {
                        out.push(r.map(|f| f.seq == *seq && &f.message == m));
                    }
                }
                Example::Device(seq, m) => {
                    if let Some(r) = d.push::<DeviceMessage>(b) {
                        out.push(r.map(|f| f.seq == *seq && &f.message == m));
                    }
                }
            }
        }
        out
    }

    fn describe(&self) -> String {
        match self {
            Example::Host(seq, m) => format!("host → device, seq {seq}: `{m:?}`"),
            Example::Device(seq, m) => format!("device → host, seq {seq}: `{m:?}`"),
        }
    }
}

fn name24(s: &str) -> heapless::String<24> {
    heapless::String::try_from(s).unwrap()
}

fn name16(s: &str) -> heapless::String<16> {
    heapless::String::try_from(s).unwrap()
}

/// The coil constants of the simulator's default rig, mT/A (`hil-sim coil`
/// prints them): the `info` example is what the simulator answers.
const SIM_MT_PER_A: [f32; 3] = [1.037_511_1, 1.305_470_7, 0.677_840_6];

/// Every message variant at least once, in wire order.
fn examples() -> Vec<(&'static str, Example)> {
    use Example::{Device as D, Host as H};
    let crawl = Segment {
        duration_us: 500_000,
        repeat: 4,
        axes: [
            Waveform::ZERO,
            Waveform::square(10.0, 2.0, 0.0),
            Waveform::square(10.0, 2.0, 180.0),
        ],
    };
    vec![
        (
            "hello",
            H(
                1,
                HostMessage::Hello {
                    version: PROTOCOL_VERSION,
                },
            ),
        ),
        ("ping", H(2, HostMessage::Ping)),
        (
            "set-waveforms",
            H(
                3,
                HostMessage::SetWaveforms {
                    axes: [
                        Waveform::constant(10.0),
                        Waveform::sine(5.0, 2.0, 90.0),
                        Waveform::ramp(0.0, -15.0, 0.75),
                    ],
                },
            ),
        ),
        (
            "program-begin",
            H(
                4,
                HostMessage::ProgramBegin {
                    id: 7,
                    segments: 1,
                    checksum: segment::program_checksum([&crawl]),
                },
            ),
        ),
        (
            "program-segment",
            H(
                5,
                HostMessage::ProgramSegment {
                    index: 0,
                    segment: crawl,
                },
            ),
        ),
        ("program-commit", H(6, HostMessage::ProgramCommit { id: 7 })),
        (
            "run-now",
            H(
                7,
                HostMessage::Run {
                    id: 7,
                    start: Start::Now,
                },
            ),
        ),
        (
            "run-at-tick",
            H(
                8,
                HostMessage::Run {
                    id: 7,
                    start: Start::AtTick(300_000),
                },
            ),
        ),
        ("stop", H(9, HostMessage::Stop)),
        ("emergency-stop", H(10, HostMessage::EmergencyStop)),
        ("clear-fault", H(11, HostMessage::ClearFault)),
        ("get-status", H(12, HostMessage::GetStatus)),
        ("subscribe", H(13, HostMessage::Subscribe { rate_hz: 100 })),
        ("heartbeat", H(300, HostMessage::Heartbeat)),
        ("ack", D(2, DeviceMessage::Ack)),
        (
            "nack-limit",
            D(
                3,
                DeviceMessage::Nack(NackReason::LimitExceeded {
                    axis: Axis::X,
                    requested_mt: 30.5,
                    limit_mt: 30.0,
                }),
            ),
        ),
        (
            "nack-invalid",
            D(
                3,
                DeviceMessage::Nack(NackReason::InvalidValue {
                    field: Field::Frequency,
                    axis: Some(Axis::Z),
                }),
            ),
        ),
        (
            "nack-version",
            D(
                1,
                DeviceMessage::Nack(NackReason::VersionMismatch {
                    device: PROTOCOL_VERSION,
                }),
            ),
        ),
        (
            "nack-faulted",
            D(
                7,
                DeviceMessage::Nack(NackReason::Faulted {
                    fault: Fault::LinkLost,
                }),
            ),
        ),
        (
            "nack-malformed",
            D(9, DeviceMessage::Nack(NackReason::MalformedMessage)),
        ),
        (
            "info",
            D(
                1,
                DeviceMessage::Info(Info {
                    firmware: name24("helmsman-sim"),
                    firmware_version: name16("0.1.0"),
                    protocol_version: PROTOCOL_VERSION,
                    limits_mt: limits::FIELD_LIMIT_MT,
                    slew_mt_per_s: [500.0; 3],
                    field_per_current_mt_per_a: SIM_MT_PER_A,
                    magnitude_limit_mt: None,
                    tick_hz: 10_000,
                    program_capacity: 1024,
                    watchdog_ms: 500,
                    capabilities: Info::CAP_SIMULATED
                        | Info::CAP_CURRENT_SENSE
                        | Info::CAP_TELEMETRY
                        | Info::CAP_START_AT_TICK,
                }),
            ),
        ),
        (
            "status",
            D(
                12,
                DeviceMessage::Status(Status {
                    tick: 123_456,
                    state: State::Running,
                    fault: None,
                    program: Some(7),
                    segment: Some(0),
                    setpoint_mt: [0.0, 10.0, -10.0],
                    current_a: [0.0, 5.0, -5.0],
                    temperature_rise_k: [0.0, 1.5, 1.5],
                    further_faults: 0,
                    tick_backlog: 1,
                    worst_tick_backlog: 3,
                    rx_overflows: 2,
                    rx_errors: 300,
                }),
            ),
        ),
        (
            "telemetry",
            D(
                40,
                DeviceMessage::Telemetry(Telemetry {
                    tick: 20_000,
                    state: State::Holding,
                    segment: None,
                    setpoint_mt: [10.0, 0.0, 0.0],
                    current_a: [5.0, 0.0, 0.0],
                }),
            ),
        ),
        (
            "fault",
            D(
                41,
                DeviceMessage::Fault(FaultRecord {
                    fault: Fault::Overcurrent { axis: Axis::Y },
                    tick: 5000,
                }),
            ),
        ),
    ]
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn unhex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .filter(|t| *t != "|")
        .map(|t| u8::from_str_radix(t, 16).unwrap_or_else(|_| panic!("bad hex byte {t:?}")))
        .collect()
}

/// The raw frame (before COBS) of an encoded wire frame, split for display.
fn raw_of(wire: &[u8]) -> Vec<u8> {
    let mut raw = [0u8; MAX_FRAME_LEN];
    let n = cobs::decode(&wire[..wire.len() - 1], &mut raw).unwrap();
    raw[..n].to_vec()
}

/// `name -> (raw, wire)` from the document's example blocks.
fn documented() -> Vec<(String, Vec<u8>, Vec<u8>)> {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md"))
        .expect("docs/protocol.md is readable");
    let mut out = Vec::new();
    let mut lines = doc.lines();
    while let Some(line) = lines.next() {
        let Some(rest) = line.strip_prefix("#### Example `") else {
            continue;
        };
        let name = rest.trim_end_matches('`').to_string();
        let (mut raw, mut wire) = (None, None);
        for l in lines.by_ref() {
            if let Some(r) = l.strip_prefix("raw:") {
                raw = Some(unhex(r));
            } else if let Some(w) = l.strip_prefix("wire:") {
                wire = Some(unhex(w));
                break;
            }
        }
        out.push((
            name.clone(),
            raw.unwrap_or_else(|| panic!("example {name} has no raw: line")),
            wire.unwrap_or_else(|| panic!("example {name} has no wire: line")),
        ));
    }
    out
}

#[test]
fn every_example_is_documented_and_matches_the_crate() {
    let doc = documented();
    let ex = examples();
    let names: Vec<_> = ex.iter().map(|(n, _)| n.to_string()).collect();
    let doc_names: Vec<_> = doc.iter().map(|(n, _, _)| n.clone()).collect();
    assert_eq!(
        names, doc_names,
        "examples in docs/protocol.md differ from the crate's list"
    );
    for ((name, example), (_, raw, wire)) in ex.iter().zip(&doc) {
        assert_eq!(
            &example.encode(),
            wire,
            "{name}: encoding differs from the document"
        );
        assert_eq!(
            &raw_of(wire),
            raw,
            "{name}: raw bytes differ from the document"
        );
        assert_eq!(
            example.decode_matches(wire),
            vec![Ok(true)],
            "{name}: does not decode back"
        );
        // The CRC in the document is CRC-32/ISO-HDLC over the bytes before it.
        let (body, crc) = raw.split_at(raw.len() - 4);
        assert_eq!(CRC32.checksum(body).to_le_bytes(), crc, "{name}: CRC");
    }
}

#[test]
fn every_message_variant_has_an_example() {
    // Kind bytes are the variant indexes: the host list must cover 0..=12 and
    // the device list 0..=5, so adding a variant without an example fails here.
    let mut host = std::collections::BTreeSet::new();
    let mut device = std::collections::BTreeSet::new();
    for (_, e) in examples() {
        let raw = raw_of(&e.encode());
        match e {
            Example::Host(..) => host.insert(raw[3]),
            Example::Device(..) => device.insert(raw[3]),
        };
    }
    assert_eq!(host, (0..=12).collect());
    assert_eq!(device, (0..=5).collect());
    assert_eq!((HostMessage::KINDS, DeviceMessage::KINDS), (13, 6));
    // And there is no variant past the last one: kind 13 / 6 is unknown.
    for (kind, is_host) in [(13u8, true), (6u8, false)] {
        let mut raw = vec![PROTOCOL_VERSION, 1, 0, kind];
        let crc = CRC32.checksum(&raw);
        raw.extend_from_slice(&crc.to_le_bytes());
        let got_unknown = if is_host {
            frame::decode_raw::<HostMessage>(&raw) == Err(FrameError::UnknownMessage { seq: 1 })
        } else {
            frame::decode_raw::<DeviceMessage>(&raw) == Err(FrameError::UnknownMessage { seq: 1 })
        };
        assert!(got_unknown, "kind {kind} should be unknown");
    }
}

#[test]
fn every_single_bit_flip_of_every_example_is_rejected() {
    for (name, example) in examples() {
        let wire = example.encode();
        for i in 0..wire.len() {
            for bit in 0..8 {
                let mut bad = wire.clone();
                bad[i] ^= 1 << bit;
                // A flipped delimiter leaves the frame open; the next frame's
                // delimiter then closes it, so feed one more delimiter.
                bad.push(0);
                let got = example.decode_matches(&bad);
                assert!(
                    got.iter().all(|r| r.is_err()),
                    "{name}: flipping bit {bit} of byte {i} gave {got:?}"
                );
            }
        }
    }
}

#[test]
fn largest_messages_fit_one_frame() {
    for (name, e) in examples() {
        assert!(raw_of(&e.encode()).len() <= MAX_RAW_LEN, "{name}");
    }
}

/// Prints the example sections of docs/protocol.md.
#[test]
#[ignore = "generator for docs/protocol.md"]
fn print_examples() {
    for (name, e) in examples() {
        let wire = e.encode();
        let raw = raw_of(&wire);
        let payload = &raw[3..raw.len() - 4];
        println!("#### Example `{name}`\n\n{}\n", e.describe());
        println!("```text");
        println!(
            "raw:  {} | {} | {}",
            hex(&raw[..3]),
            hex(payload),
            hex(&raw[raw.len() - 4..])
        );
        println!("wire: {}", hex(&wire));
        println!("```\n");
    }
}
