//! Limits the device keeps whatever arrives: hostile requests framed by
//! hand (the protocol's framing only, none of the host library's checks),
//! sent to the real backends over their serial port. Each one must get its
//! typed refusal and change nothing: not the state, not the field, not the
//! stored program, not a latched fault.
//!
//! The QEMU variant needs the image of `scripts/build-firmware` and
//! `qemu-system-arm`; without them it fails saying so.

use std::time::Duration;

use anyhow::{ensure, Context, Result};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    Axis, DeviceMessage, Field, HostMessage, NackReason, Segment, Shape, Status, Waveform,
    MAX_FRAME_LEN,
};
use helmsman_tests::{with_connected, Backend, Client, HilSim, Qemu};

/// What must not change across a refused request.
fn fingerprint(s: &Status) -> String {
    format!(
        "{:?} {:?} {:?} {:?} {:?}",
        s.state, s.fault, s.program, s.segment, s.setpoint_mt
    )
}

fn field(field: Field, axis: Option<Axis>) -> NackReason {
    NackReason::InvalidValue { field, axis }
}

fn with_axis(axis: Axis, w: Waveform) -> [Waveform; 3] {
    let mut axes = [Waveform::ZERO; 3];
    axes[axis.index()] = w;
    axes
}

fn segment(axes: [Waveform; 3]) -> Segment {
    Segment {
        duration_us: 100_000,
        repeat: 1,
        axes,
    }
}

/// Whether `got` is the refusal `want` (limit values compared loosely: the
/// device reports the peak it computed, which must pass the limit it
/// reports, and may have a limit tighter than the protocol's).
fn same_refusal(got: &NackReason, want: &NackReason) -> bool {
    match (got, want) {
        (
            NackReason::LimitExceeded {
                axis: a,
                limit_mt: l,
                requested_mt: r,
            },
            NackReason::LimitExceeded {
                axis: b,
                limit_mt: m,
                ..
            },
        ) => a == b && l <= m && r > l,
        (NackReason::ProgramTooLarge { .. }, NackReason::ProgramTooLarge { .. }) => true,
        _ => got == want,
    }
}

/// Every hostile field command and the refusal it must get.
fn hostile_waveforms() -> Vec<(&'static str, [Waveform; 3], NackReason)> {
    let limit = |axis, mt| NackReason::LimitExceeded {
        axis,
        requested_mt: mt,
        limit_mt: helmsman_protocol::limits::FIELD_LIMIT_MT[Axis::index(axis)],
    };
    let mut square = Waveform::square(5.0, 2.0, 0.0);
    square.shape = Shape::Square { duty: 0.0 };
    let mut nan_duty = square;
    nan_duty.shape = Shape::Square { duty: f32::NAN };
    vec![
        (
            "x 30.1 mT",
            with_axis(Axis::X, Waveform::constant(30.1)),
            limit(Axis::X, 30.1),
        ),
        (
            "y 25.1 mT",
            with_axis(Axis::Y, Waveform::constant(-25.1)),
            limit(Axis::Y, 25.1),
        ),
        (
            "z 15.1 mT",
            with_axis(Axis::Z, Waveform::constant(15.1)),
            limit(Axis::Z, 15.1),
        ),
        (
            "z sine peaking at 15.1 mT",
            with_axis(
                Axis::Z,
                Waveform {
                    offset_mt: 10.1,
                    ..Waveform::sine(5.0, 0.5, 0.0)
                },
            ),
            limit(Axis::Z, 15.1),
        ),
        (
            "NaN offset",
            with_axis(Axis::Y, Waveform::constant(f32::NAN)),
            field(Field::Offset, Some(Axis::Y)),
        ),
        (
            "+inf amplitude",
            with_axis(Axis::X, Waveform::sine(f32::INFINITY, 1.0, 0.0)),
            field(Field::Amplitude, Some(Axis::X)),
        ),
        (
            "-inf offset",
            with_axis(Axis::Z, Waveform::constant(f32::NEG_INFINITY)),
            field(Field::Offset, Some(Axis::Z)),
        ),
        (
            "NaN frequency",
            with_axis(Axis::X, Waveform::sine(1.0, f32::NAN, 0.0)),
            field(Field::Frequency, Some(Axis::X)),
        ),
        (
            "zero frequency",
            with_axis(Axis::X, Waveform::sine(1.0, 0.0, 0.0)),
            field(Field::Frequency, Some(Axis::X)),
        ),
        (
            "negative frequency",
            with_axis(Axis::Y, Waveform::sine(1.0, -2.0, 0.0)),
            field(Field::Frequency, Some(Axis::Y)),
        ),
        (
            "absurd frequency 1e9 Hz",
            with_axis(Axis::Y, Waveform::square(1.0, 1e9, 0.0)),
            field(Field::Frequency, Some(Axis::Y)),
        ),
        (
            "ramp of negative duration",
            with_axis(Axis::X, Waveform::ramp(0.0, 5.0, -1.0)),
            field(Field::Frequency, Some(Axis::X)),
        ),
        (
            "ramp of zero duration",
            with_axis(Axis::X, Waveform::ramp(0.0, 5.0, 0.0)),
            field(Field::Frequency, Some(Axis::X)),
        ),
        (
            "phase 1e30 deg",
            with_axis(Axis::Z, Waveform::sine(1.0, 1.0, 1e30)),
            field(Field::Phase, Some(Axis::Z)),
        ),
        (
            "duty 0",
            with_axis(Axis::Y, square),
            field(Field::Duty, Some(Axis::Y)),
        ),
        (
            "duty NaN",
            with_axis(Axis::Y, nan_duty),
            field(Field::Duty, Some(Axis::Y)),
        ),
    ]
}

/// Every hostile segment and the refusal it must get.
fn hostile_segments() -> Vec<(&'static str, Segment, NackReason)> {
    let ok = segment([Waveform::constant(1.0); 3]);
    let mut out: Vec<(&'static str, Segment, NackReason)> = vec![
        (
            "zero duration",
            Segment {
                duration_us: 0,
                ..ok
            },
            field(Field::Duration, None),
        ),
        (
            "duration u32::MAX us",
            Segment {
                duration_us: u32::MAX,
                ..ok
            },
            field(Field::Duration, None),
        ),
        (
            "zero repeats",
            Segment { repeat: 0, ..ok },
            field(Field::Repeat, None),
        ),
        (
            "10001 repeats",
            Segment {
                repeat: 10_001,
                ..ok
            },
            field(Field::Repeat, None),
        ),
        (
            "65535 repeats",
            Segment {
                repeat: u16::MAX,
                ..ok
            },
            field(Field::Repeat, None),
        ),
    ];
    for (what, axes, reason) in hostile_waveforms() {
        out.push((what, segment(axes), reason));
    }
    out
}

/// Sends `message`, expects the refusal `want`, and checks nothing changed.
fn refused(
    client: &mut Client,
    what: &str,
    message: &HostMessage,
    want: &NackReason,
) -> Result<()> {
    let before = client.status()?;
    let got = client
        .refusal(message)
        .with_context(|| format!("{what}: accepted"))?;
    ensure!(
        same_refusal(&got, want),
        "{what}: refused with {got:?}, expected {want:?}"
    );
    let after = client.status()?;
    ensure!(
        fingerprint(&before) == fingerprint(&after),
        "{what}: the device changed\n before {before:?}\n after  {after:?}"
    );
    Ok(())
}

fn every_hostile_request_is_refused_and_changes_nothing(
    client: &mut Client,
    info: &helmsman_protocol::Info,
) -> Result<()> {
    // A held field and a stored program that nothing below may disturb.
    let stored = [segment([Waveform::constant(2.0); 3])];
    client.upload(5, &stored)?;
    client.command(&HostMessage::SetWaveforms {
        axes: [Waveform::constant(1.0), Waveform::ZERO, Waveform::ZERO],
    })?;
    std::thread::sleep(Duration::from_millis(50));

    for (what, axes, want) in hostile_waveforms() {
        refused(client, what, &HostMessage::SetWaveforms { axes }, &want)?;
    }
    // Segments are checked on arrival inside an upload; the upload and the
    // stored program 5 stay as they were.
    for (what, seg, want) in hostile_segments() {
        client.command(&HostMessage::ProgramBegin {
            id: 6,
            segments: 1,
            checksum: program_checksum([&seg]),
        })?;
        refused(
            client,
            what,
            &HostMessage::ProgramSegment {
                index: 0,
                segment: seg,
            },
            &want,
        )?;
        // The refused segment was not stored: the commit finds it missing.
        let reply = client.request(&HostMessage::ProgramCommit { id: 6 })?;
        ensure!(
            reply == DeviceMessage::Nack(NackReason::IncompleteProgram { missing: 0 }),
            "{what}: commit after the refused segment answered {reply:?}"
        );
    }
    // Oversize and empty programs.
    let capacity = info.program_capacity;
    for (what, segments, want) in [
        (
            "one segment more than the capacity",
            capacity.saturating_add(1),
            NackReason::ProgramTooLarge { capacity },
        ),
        (
            "65535 segments",
            u16::MAX,
            NackReason::ProgramTooLarge { capacity },
        ),
        ("zero segments", 0, field(Field::SegmentCount, None)),
    ] {
        refused(
            client,
            what,
            &HostMessage::ProgramBegin {
                id: 7,
                segments,
                checksum: 0,
            },
            &want,
        )?;
    }
    refused(
        client,
        "segment index past the count",
        &HostMessage::ProgramSegment {
            index: 9,
            segment: stored[0],
        },
        &NackReason::BadSequence,
    )?;
    refused(
        client,
        "telemetry at 1001 Hz",
        &HostMessage::Subscribe { rate_hz: 1001 },
        &field(Field::TelemetryRate, None),
    )?;
    // A frame longer than the protocol allows is dropped whole, unanswered;
    // the next request is answered.
    let before = client.status()?;
    let mut junk = vec![0x11u8; 3 * MAX_FRAME_LEN];
    junk.push(0);
    client.send_raw(&junk)?;
    let after = client.status()?;
    ensure!(
        fingerprint(&before) == fingerprint(&after),
        "an oversize frame changed the device"
    );
    ensure!(
        after.program == Some(5),
        "stored program: {:?}",
        after.program
    );
    // Still the field the test set, never anything a refused request asked.
    ensure!(
        (after.setpoint_mt[0] - 1.0).abs() < 1e-3 && after.setpoint_mt[1..] == [0.0, 0.0],
        "{after:?}"
    );
    client.command(&HostMessage::Stop)?;
    Ok(())
}

fn run<B: Backend>() {
    with_connected::<B>(|mut client, info| {
        every_hostile_request_is_refused_and_changes_nothing(&mut client, &info)
    });
}

#[test]
fn hil_sim_refuses_every_hostile_request() {
    run::<HilSim>();
}

#[test]
fn qemu_refuses_every_hostile_request() {
    run::<Qemu>();
}

/// Emergency stop during a program: the device latches it on the tick it
/// executes it and the field is exactly zero from there. The latency is
/// measured from the tick of a status read just before the stop was sent,
/// so it includes one round trip of the line.
fn emergency_stop_latency(client: &mut Client) -> Result<u64> {
    let program = [Segment {
        duration_us: 30_000_000,
        repeat: 1,
        axes: [
            Waveform::sine(20.0, 2.0, 0.0),
            Waveform::constant(-15.0),
            Waveform::constant(10.0),
        ],
    }];
    client.upload(8, &program)?;
    client.command(&HostMessage::Run {
        id: 8,
        start: helmsman_protocol::Start::Now,
    })?;
    std::thread::sleep(Duration::from_millis(100));
    let before = client.status()?;
    ensure!(before.setpoint_mt != [0.0; 3], "field not on: {before:?}");
    client.command(&HostMessage::EmergencyStop)?;
    let after = client.status()?;
    let fault = after.fault.context("no fault after EmergencyStop")?;
    ensure!(
        fault.fault == helmsman_protocol::Fault::EmergencyStop,
        "latched {fault:?}"
    );
    ensure!(
        after.setpoint_mt == [0.0; 3] && after.state == helmsman_protocol::State::Faulted,
        "after the stop: {after:?}"
    );
    // Equal ticks are possible: both frames can arrive between the same two
    // control ticks (the QEMU guest's clock barely moves while it idles).
    ensure!(
        fault.tick >= before.tick,
        "latched before it was sent: {fault:?} (status read at tick {})",
        before.tick
    );
    client.command(&HostMessage::ClearFault)?;
    Ok(fault.tick - before.tick)
}

fn estop<B: Backend>() {
    with_connected::<B>(|mut client, info| {
        let ticks = emergency_stop_latency(&mut client)?;
        println!(
            "{}: emergency stop latched {ticks} ticks ({:.2} ms) after the status read before it",
            B::NAME,
            ticks as f64 * 1000.0 / f64::from(info.tick_hz)
        );
        Ok(())
    });
}

#[test]
fn hil_sim_emergency_stop_zeroes_at_once() {
    estop::<HilSim>();
}

#[test]
fn qemu_emergency_stop_zeroes_at_once() {
    estop::<Qemu>();
}
