//! The conformance suite: what every backend (the QEMU image, the simulator,
//! a board) must do, checked over its serial port exactly as a host sees it.
//!
//! Each check runs against a freshly started backend. Checks run one at a
//! time (a process-wide lock): the backends are real-time processes, and
//! several of them competing for two cores would test the machine, not the
//! device. Durations are asserted in device ticks read from the device's own
//! replies, never in wall-clock time; wall-clock deadlines only bound how
//! long a check waits before it fails.
//!
//! The QEMU checks need `scripts/build-firmware` to have built the image and
//! `qemu-system-arm` on `PATH`; the simulator checks need the `hil-sim`
//! binary (`cargo build -p helmsman-sim`). A missing piece fails the check
//! with a message saying what to build or install; nothing is skipped.

use std::thread;
use std::time::{Duration, Instant};

use anyhow::{bail, ensure, Context, Result};
use helmsman_protocol::frame::{self, encode_versioned};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    Axis, DeviceMessage, Fault, HostMessage, Info, NackReason, Segment, Start, State, Status,
    Waveform, MAX_FRAME_LEN, PROTOCOL_VERSION,
};
use helmsman_tests::{with_connected, Backend, Client, HilSim, Qemu};

/// A connected backend.
struct Session {
    client: Client,
    info: Info,
}

/// Starts `B`, connects, runs `check`, and fails with the backend's output.
fn run<B: Backend>(check: fn(&mut Session) -> Result<()>) {
    with_connected::<B>(|client, info| {
        let mut session = Session { client, info };
        check(&mut session)?;
        ensure!(
            session.client.damaged_frames() == 0,
            "{} damaged frames came from the device",
            session.client.damaged_frames()
        );
        Ok(())
    });
}

macro_rules! suite {
    ($module:ident, $backend:ty) => {
        mod $module {
            use super::*;

            #[test]
            fn handshake_and_version_check() {
                run::<$backend>(super::handshake_and_version_check);
            }

            #[test]
            fn limits_are_refused_on_every_axis() {
                run::<$backend>(super::limits_are_refused_on_every_axis);
            }

            #[test]
            fn program_upload_run_and_stop() {
                run::<$backend>(super::program_upload_run_and_stop);
            }

            #[test]
            fn emergency_stop_during_a_program() {
                run::<$backend>(super::emergency_stop_during_a_program);
            }

            #[test]
            fn watchdog_ramps_down_when_the_host_goes_silent() {
                run::<$backend>(super::watchdog_ramps_down_when_the_host_goes_silent);
            }

            #[test]
            fn a_retransmission_is_answered_not_executed_again() {
                run::<$backend>(super::a_retransmission_is_answered_not_executed_again);
            }

            #[test]
            fn garbage_on_the_line_then_a_valid_request_is_answered() {
                run::<$backend>(super::garbage_on_the_line_then_a_valid_request_is_answered);
            }
        }
    };
}

suite!(qemu, Qemu);
// Until `hil-sim serve` exists these fail with "cannot start the backend".
suite!(hil_sim, HilSim);

/// Beyond the protocol's contract (a host waits for each reply), so for the
/// QEMU board only: its UART must not lose a byte of requests sent back to
/// back at the line's full rate, and answer every one.
#[test]
fn qemu_answers_every_request_of_a_burst() {
    run::<Qemu>(burst_of_requests_is_answered_in_full);
}

// ---------------------------------------------------------------- checks

fn handshake_and_version_check(s: &mut Session) -> Result<()> {
    let info = &s.info;
    ensure!(
        info.protocol_version == PROTOCOL_VERSION,
        "Info names protocol {}",
        info.protocol_version
    );
    ensure!(!info.firmware.is_empty(), "Info has no firmware name");
    ensure!(info.tick_hz > 0, "Info has tick_hz 0");
    ensure!(info.watchdog_ms > 0, "Info has no link watchdog");
    ensure!(info.program_capacity > 0, "Info has program capacity 0");
    for axis in Axis::ALL {
        let (limit, rig) = (
            info.limits_mt[axis.index()],
            helmsman_protocol::limits::FIELD_LIMIT_MT[axis.index()],
        );
        ensure!(
            limit > 0.0 && limit <= rig,
            "axis {axis} limit {limit} mT is not within (0, {rig}]"
        );
        ensure!(
            info.slew_mt_per_s[axis.index()] > 0.0,
            "axis {axis} has no slew limit"
        );
    }

    // Hello of another version, in a frame of this version.
    let other = PROTOCOL_VERSION.wrapping_add(1);
    let reply = s.client.request(&HostMessage::Hello { version: other })?;
    ensure!(
        reply
            == DeviceMessage::Nack(NackReason::VersionMismatch {
                device: PROTOCOL_VERSION
            }),
        "Hello {{ version: {other} }} was answered with {reply:?}"
    );

    // A whole frame of another version: intact, so answered with its seq.
    let seq = s.client.next_seq().wrapping_add(100);
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = encode_versioned(other, seq, &HostMessage::Ping, &mut wire)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    s.client.send_raw(&wire[..n])?;
    let reply = s.client.reply_to(seq, Duration::from_secs(2))?;
    ensure!(
        reply
            == DeviceMessage::Nack(NackReason::VersionMismatch {
                device: PROTOCOL_VERSION
            }),
        "a version-{other} frame was answered with {reply:?}"
    );

    // An intact frame of this version with a kind nobody knows.
    let seq = seq.wrapping_add(1);
    s.client
        .send_raw(&raw_frame(PROTOCOL_VERSION, seq, &[0xC8]))?;
    let reply = s.client.reply_to(seq, Duration::from_secs(2))?;
    ensure!(
        reply == DeviceMessage::Nack(NackReason::UnknownMessage),
        "an unknown kind was answered with {reply:?}"
    );

    // And the session goes on.
    s.client.command(&HostMessage::Ping)?;
    let again = s.client.request(&HostMessage::Hello {
        version: PROTOCOL_VERSION,
    })?;
    ensure!(
        again == DeviceMessage::Info(s.info.clone()),
        "a second Hello gave {again:?}"
    );
    Ok(())
}

fn limits_are_refused_on_every_axis(s: &mut Session) -> Result<()> {
    for axis in Axis::ALL {
        let limit = s.info.limits_mt[axis.index()];
        let over = [
            Waveform::constant(limit + 0.5),
            Waveform::constant(-(limit + 0.5)),
            Waveform {
                offset_mt: limit * 0.5,
                ..Waveform::square(limit * 0.5 + 0.5, 2.0, 0.0)
            },
        ];
        for waveform in over {
            let mut axes = [Waveform::ZERO; 3];
            axes[axis.index()] = waveform;
            let reason = s.client.refusal(&HostMessage::SetWaveforms { axes })?;
            match reason {
                NackReason::LimitExceeded {
                    axis: named,
                    requested_mt,
                    limit_mt,
                } => {
                    ensure!(
                        named == axis,
                        "{waveform:?} on {axis} was refused for axis {named}"
                    );
                    ensure!(
                        limit_mt == limit,
                        "refusal on {axis} names limit {limit_mt}, Info says {limit}"
                    );
                    ensure!(
                        (requested_mt - waveform.peak_mt()).abs() < 1e-3,
                        "refusal on {axis} names peak {requested_mt}, the waveform's is {}",
                        waveform.peak_mt()
                    );
                }
                other => bail!("{waveform:?} on {axis} was refused with {other:?}"),
            }
        }
        // Not a number is refused as such, naming the axis.
        let mut axes = [Waveform::ZERO; 3];
        axes[axis.index()] = Waveform::constant(f32::NAN);
        let reason = s.client.refusal(&HostMessage::SetWaveforms { axes })?;
        ensure!(
            matches!(reason, NackReason::InvalidValue { axis: Some(a), .. } if a == axis),
            "NaN on {axis} was refused with {reason:?}"
        );

        // The same limit holds inside a program.
        let mut segment = Segment {
            duration_us: 100_000,
            repeat: 1,
            axes: [Waveform::ZERO; 3],
        };
        segment.axes[axis.index()] = Waveform::constant(limit + 0.5);
        s.client.command(&HostMessage::ProgramBegin {
            id: 40 + axis.index() as u32,
            segments: 1,
            checksum: program_checksum([&segment]),
        })?;
        let reason = s
            .client
            .refusal(&HostMessage::ProgramSegment { index: 0, segment })?;
        ensure!(
            matches!(reason, NackReason::LimitExceeded { axis: a, .. } if a == axis),
            "an over-limit segment on {axis} was refused with {reason:?}"
        );
        let reason = s.client.refusal(&HostMessage::ProgramCommit {
            id: 40 + axis.index() as u32,
        })?;
        ensure!(
            matches!(reason, NackReason::IncompleteProgram { missing: 0 }),
            "committing without the refused segment gave {reason:?}"
        );
    }

    // Nothing of that reached the coils.
    let status = s.client.status()?;
    ensure!(
        status.state == State::Idle,
        "state after refusals: {status:?}"
    );
    ensure!(
        status.setpoint_mt == [0.0; 3],
        "setpoint after refusals: {status:?}"
    );
    ensure!(
        status.program.is_none(),
        "a refused program was stored: {status:?}"
    );

    // The limits are inclusive: exactly the limit, one axis at a time, is accepted.
    for axis in Axis::ALL {
        let limit = s.info.limits_mt[axis.index()];
        let mut axes = [Waveform::ZERO; 3];
        axes[axis.index()] = Waveform::constant(-limit);
        s.client
            .command(&HostMessage::SetWaveforms { axes })
            .with_context(|| format!("-{limit} mT on {axis}, exactly the limit"))?;
    }
    s.client.command(&HostMessage::Stop)?;
    Ok(())
}

fn program_upload_run_and_stop(s: &mut Session) -> Result<()> {
    let target = [6.0, -5.0, 4.0];
    let hold = Segment {
        duration_us: 1_000_000,
        repeat: 1,
        axes: target.map(Waveform::constant),
    };
    let wobble = Segment {
        duration_us: 500_000,
        repeat: 20,
        axes: [
            Waveform::constant(3.0),
            Waveform::square(5.0, 2.0, 0.0),
            Waveform::square(5.0, 2.0, 180.0),
        ],
    };
    let program = [hold, wobble];

    // Refusals first: a wrong checksum, a program that is not there.
    s.client.command(&HostMessage::ProgramBegin {
        id: 7,
        segments: 2,
        checksum: program_checksum(&program) ^ 1,
    })?;
    for (index, segment) in (0u16..).zip(&program) {
        s.client.command(&HostMessage::ProgramSegment {
            index,
            segment: *segment,
        })?;
    }
    let reason = s.client.refusal(&HostMessage::ProgramCommit { id: 7 })?;
    ensure!(
        matches!(reason, NackReason::ChecksumMismatch { .. }),
        "a wrong checksum gave {reason:?}"
    );
    let reason = s.client.refusal(&HostMessage::Run {
        id: 7,
        start: Start::Now,
    })?;
    ensure!(
        reason == NackReason::NoProgram { id: 7 },
        "running a refused program gave {reason:?}"
    );
    let capacity = s.info.program_capacity;
    let reason = s.client.refusal(&HostMessage::ProgramBegin {
        id: 8,
        segments: capacity.saturating_add(1),
        checksum: 0,
    })?;
    ensure!(
        reason == NackReason::ProgramTooLarge { capacity },
        "{} segments gave {reason:?}",
        capacity.saturating_add(1)
    );

    // Upload, run: the setpoint reaches the first segment's field and the
    // coil current follows it.
    s.client.upload(7, &program)?;
    ensure!(
        s.client.status()?.program == Some(7),
        "program 7 not stored"
    );
    s.client.command(&HostMessage::Run {
        id: 7,
        start: Start::Now,
    })?;
    let running = wait_for(s, "segment 0's field", |st| {
        st.state == State::Running && st.segment == Some(0) && close(st.setpoint_mt, target, 0.05)
    })?;
    ensure!(running.program == Some(7), "{running:?}");
    let current = wait_for(s, "coil currents to follow the field", |st| {
        st.segment == Some(0) && (0..3).all(|i| st.current_a[i] * target[i] > 0.0)
    })?;
    ensure!(
        current.state == State::Running,
        "state while the current settles: {current:?}"
    );

    // The sequencer moves on to segment 1; an upload now is refused.
    wait_for(s, "segment 1", |st| st.segment == Some(1))?;
    let reason = s.client.refusal(&HostMessage::ProgramBegin {
        id: 9,
        segments: 1,
        checksum: 0,
    })?;
    ensure!(
        reason == NackReason::Busy,
        "an upload while running gave {reason:?}"
    );

    // Stop ramps everything to zero and leaves the device idle, not faulted.
    s.client.command(&HostMessage::Stop)?;
    let stopped = wait_for(s, "idle after Stop", |st| st.state == State::Idle)?;
    ensure!(
        stopped.setpoint_mt == [0.0; 3],
        "setpoint after Stop: {stopped:?}"
    );
    ensure!(stopped.fault.is_none(), "Stop latched a fault: {stopped:?}");
    ensure!(
        stopped.program == Some(7),
        "Stop dropped the program: {stopped:?}"
    );
    Ok(())
}

fn emergency_stop_during_a_program(s: &mut Session) -> Result<()> {
    let target = [8.0, 8.0, -6.0];
    let program = [Segment {
        duration_us: 60_000_000,
        repeat: 1,
        axes: target.map(Waveform::constant),
    }];
    s.client.upload(3, &program)?;
    s.client.command(&HostMessage::Run {
        id: 3,
        start: Start::Now,
    })?;
    wait_for(s, "the program's field", |st| {
        st.state == State::Running && close(st.setpoint_mt, target, 0.05)
    })?;

    s.client.clear_events();
    s.client.command(&HostMessage::EmergencyStop)?;
    // Zero output at once: the very next status already shows it.
    let status = s.client.status()?;
    ensure!(
        status.state == State::Faulted,
        "state after EmergencyStop: {status:?}"
    );
    ensure!(
        status.setpoint_mt == [0.0; 3],
        "setpoint after EmergencyStop: {status:?}"
    );
    ensure!(
        matches!(status.fault, Some(r) if r.fault == Fault::EmergencyStop),
        "fault after EmergencyStop: {status:?}"
    );
    let event = s.client.next_event(Duration::from_secs(2))?;
    ensure!(
        matches!(event, Some(DeviceMessage::Fault(r)) if r.fault == Fault::EmergencyStop),
        "the Fault event after EmergencyStop: {event:?}"
    );

    // Latched: nothing turns the fields on until ClearFault.
    let faulted = NackReason::Faulted {
        fault: Fault::EmergencyStop,
    };
    let reason = s.client.refusal(&HostMessage::Run {
        id: 3,
        start: Start::Now,
    })?;
    ensure!(reason == faulted, "Run while faulted gave {reason:?}");
    let reason = s.client.refusal(&HostMessage::SetWaveforms {
        axes: [Waveform::constant(1.0), Waveform::ZERO, Waveform::ZERO],
    })?;
    ensure!(
        reason == faulted,
        "SetWaveforms while faulted gave {reason:?}"
    );
    let status = s.client.status()?;
    ensure!(
        status.setpoint_mt == [0.0; 3],
        "setpoint while faulted: {status:?}"
    );

    s.client.command(&HostMessage::ClearFault)?;
    let status = s.client.status()?;
    ensure!(
        status.state == State::Idle && status.fault.is_none(),
        "after ClearFault: {status:?}"
    );
    s.client.command(&HostMessage::Run {
        id: 3,
        start: Start::Now,
    })?;
    s.client.command(&HostMessage::Stop)?;
    Ok(())
}

fn watchdog_ramps_down_when_the_host_goes_silent(s: &mut Session) -> Result<()> {
    let target = [10.0, -8.0, 5.0];
    s.client.command(&HostMessage::SetWaveforms {
        axes: target.map(Waveform::constant),
    })?;
    wait_for(s, "the field to be on", |st| {
        st.state == State::Holding && close(st.setpoint_mt, target, 0.05)
    })?;
    let rate_hz = 100u16;
    s.client.command(&HostMessage::Subscribe { rate_hz })?;
    // The last host traffic; the device's tick read from its reply.
    let silent_from = s.client.status()?.tick;

    let tick_hz = f64::from(s.info.tick_hz);
    let watchdog_ticks = f64::from(s.info.watchdog_ms) * tick_hz / 1000.0;
    let ramp_ticks = (0..3)
        .map(|i| f64::from(target[i]).abs() / f64::from(s.info.slew_mt_per_s[i]))
        .fold(0.0, f64::max)
        * tick_hz;
    // One telemetry period of sampling, and 2 ms for the reply's own latency.
    let slack = tick_hz / f64::from(rate_hz) + tick_hz * 0.002;
    let latest_zero = silent_from as f64 + watchdog_ticks + ramp_ticks + slack;

    // Silence. Device time may run slower than the wall clock (QEMU on a
    // loaded machine), so the wait is generous; the bounds are in ticks.
    let wait = Duration::from_secs_f64(
        10.0 * (f64::from(s.info.watchdog_ms) / 1000.0 + ramp_ticks / tick_hz) + 5.0,
    );
    let deadline = Instant::now() + wait;
    let mut zero_at = None;
    let mut fault_event = None;
    let mut samples = 0;
    while zero_at.is_none() || fault_event.is_none() {
        let left = deadline.saturating_duration_since(Instant::now());
        ensure!(
            !left.is_zero(),
            "after {wait:?} of silence: zero reached at {zero_at:?}, fault event {fault_event:?}"
        );
        match s.client.next_event(left)? {
            Some(DeviceMessage::Telemetry(t)) => {
                samples += 1;
                if (t.tick as f64) < silent_from as f64 + watchdog_ticks - slack {
                    ensure!(
                        close(t.setpoint_mt, target, 0.05),
                        "the field changed before the watchdog timeout: tick {} \
                         ({} after the last request), {t:?}",
                        t.tick,
                        t.tick - silent_from
                    );
                }
                if zero_at.is_none() && t.setpoint_mt == [0.0; 3] {
                    zero_at = Some(t.tick);
                }
            }
            Some(DeviceMessage::Fault(r)) => fault_event = Some(r),
            Some(other) => bail!("unexpected event {other:?}"),
            None => {}
        }
    }
    let zero_at = zero_at.unwrap_or_default();
    ensure!(
        samples >= 2,
        "only {samples} telemetry samples while silent"
    );
    ensure!(
        (zero_at as f64) <= latest_zero,
        "the field reached zero {} ticks after the last request, later than the \
         watchdog ({watchdog_ticks}) plus ramp ({ramp_ticks}) plus {slack} ticks",
        zero_at - silent_from
    );
    ensure!(
        matches!(fault_event, Some(r) if r.fault == Fault::LinkLost),
        "fault event: {fault_event:?}"
    );

    // Reconnect, as a host that crashed and came back, and read the status.
    s.client.reconnect()?;
    let status = s.client.status()?;
    ensure!(
        status.setpoint_mt == [0.0; 3],
        "setpoint after reconnecting: {status:?}"
    );
    ensure!(
        status.state == State::Faulted,
        "state after reconnecting: {status:?}"
    );
    ensure!(
        matches!(status.fault, Some(r) if r.fault == Fault::LinkLost),
        "fault after reconnecting: {status:?}"
    );
    s.client.command(&HostMessage::ClearFault)?;
    Ok(())
}

fn a_retransmission_is_answered_not_executed_again(s: &mut Session) -> Result<()> {
    let segment = Segment {
        duration_us: 100_000,
        repeat: 1,
        axes: [Waveform::constant(2.0), Waveform::ZERO, Waveform::ZERO],
    };
    s.client.command(&HostMessage::ProgramBegin {
        id: 21,
        segments: 1,
        checksum: program_checksum([&segment]),
    })?;
    s.client
        .command(&HostMessage::ProgramSegment { index: 0, segment })?;
    s.client.command(&HostMessage::ProgramCommit { id: 21 })?;
    // Executed a second time, the commit would find no upload and be
    // refused; as a repeat of the last frame it gets the first reply again.
    let again = s.client.retransmit()?;
    ensure!(
        again == DeviceMessage::Ack,
        "the repeated commit was answered with {again:?}"
    );
    // A new frame with the same request is executed: now there is nothing
    // to commit.
    let reason = s.client.refusal(&HostMessage::ProgramCommit { id: 21 })?;
    ensure!(
        reason == NackReason::BadSequence,
        "a second, new commit was answered with {reason:?}"
    );
    ensure!(
        s.client.status()?.program == Some(21),
        "program 21 not stored"
    );
    Ok(())
}

fn garbage_on_the_line_then_a_valid_request_is_answered(s: &mut Session) -> Result<()> {
    let mut noise = Noise(0x2545_F491);
    // Random bytes, delimiters included.
    let random: Vec<u8> = (0..400).map(|_| noise.byte()).collect();
    s.client.send_raw(&random)?;
    s.client.send_raw(&[0])?;

    // A run longer than any frame that hides a valid EmergencyStop frame:
    // a decoder that resumes mid-run would act on it.
    let mut estop = [0u8; MAX_FRAME_LEN];
    let n = frame::encode(9_999, &HostMessage::EmergencyStop, &mut estop)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut long: Vec<u8> = (0..MAX_FRAME_LEN + 50).map(|_| noise.nonzero()).collect();
    long.extend_from_slice(&estop[..n]);
    s.client.send_raw(&long)?;

    // Invalid COBS (a code byte pointing past the delimiter).
    s.client.send_raw(&[0x09, 0x01, 0x02, 0x00])?;

    // A SetWaveforms frame with one bit flipped: the CRC must catch it.
    let mut wire = [0u8; MAX_FRAME_LEN];
    let set = HostMessage::SetWaveforms {
        axes: [Waveform::constant(12.0), Waveform::ZERO, Waveform::ZERO],
    };
    let n = frame::encode(9_998, &set, &mut wire).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    wire[n / 2] ^= 0x10;
    if wire[n / 2] == 0 {
        wire[n / 2] = 0x10;
    }
    s.client.send_raw(&wire[..n])?;

    // A frame cut short, then its delimiter never comes: the next frame's
    // bytes join it and both are dropped...
    let n = frame::encode(9_997, &set, &mut wire).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    s.client.send_raw(&wire[..n / 2])?;
    s.client.send_raw(&wire[..n])?;

    // ...and the line is clean again after one delimiter.
    s.client.send_raw(&[0])?;
    let reply = s.client.request(&HostMessage::Ping)?;
    ensure!(reply == DeviceMessage::Ack, "Ping after garbage: {reply:?}");
    ensure!(
        s.client.stale_replies() == 0,
        "the device answered {} of the garbage frames",
        s.client.stale_replies()
    );
    let status = s.client.status()?;
    ensure!(
        status.state == State::Idle && status.fault.is_none() && status.setpoint_mt == [0.0; 3],
        "garbage changed the device: {status:?}"
    );
    Ok(())
}

fn burst_of_requests_is_answered_in_full(s: &mut Session) -> Result<()> {
    // 60 frames, about 1.7 KB: more than the board's 1 KiB receive ring,
    // so it only passes if the core drains the ring as fast as it fills.
    let mut burst = Vec::new();
    for i in 0..60u32 {
        burst.push(match i % 3 {
            0 => HostMessage::Ping,
            1 => HostMessage::GetStatus,
            _ => HostMessage::ProgramCommit { id: 1000 + i },
        });
    }
    let seqs = s.client.send_burst(&burst)?;
    for (i, seq) in seqs.into_iter().enumerate() {
        let reply = s
            .client
            .reply_to(seq, Duration::from_secs(5))
            .with_context(|| format!("request {i} of the burst"))?;
        let ok = match burst[i] {
            HostMessage::Ping => reply == DeviceMessage::Ack,
            HostMessage::GetStatus => matches!(reply, DeviceMessage::Status(_)),
            _ => reply == DeviceMessage::Nack(NackReason::BadSequence),
        };
        ensure!(
            ok,
            "request {i} ({:?}) was answered with {reply:?}",
            burst[i]
        );
    }
    ensure!(
        s.client.stale_replies() == 0,
        "{} replies came out of order",
        s.client.stale_replies()
    );
    Ok(())
}

// --------------------------------------------------------------- helpers

/// Polls the status until `done` holds; fails after a generous deadline.
fn wait_for(s: &mut Session, what: &str, done: impl Fn(&Status) -> bool) -> Result<Status> {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut last = None;
    while Instant::now() < deadline {
        let status = s.client.status()?;
        if done(&status) {
            return Ok(status);
        }
        last = Some(status);
        thread::sleep(Duration::from_millis(10));
    }
    bail!("waiting for {what}: last status {last:?}")
}

/// Whether every axis of `a` is within `tolerance` mT of `b`.
fn close(a: [f32; 3], b: [f32; 3], tolerance: f32) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tolerance)
}

/// A frame around an arbitrary payload, with a correct CRC.
fn raw_frame(version: u8, seq: u16, payload: &[u8]) -> Vec<u8> {
    let mut raw = vec![version];
    raw.extend_from_slice(&seq.to_le_bytes());
    raw.extend_from_slice(payload);
    let crc = helmsman_protocol::segment::CRC32.checksum(&raw);
    raw.extend_from_slice(&crc.to_le_bytes());
    let mut wire = vec![0u8; MAX_FRAME_LEN];
    let n = cobs::encode(&raw, &mut wire);
    wire.truncate(n);
    wire.push(0);
    wire
}

/// A fixed-seed xorshift generator: the same noise on every run.
struct Noise(u32);

impl Noise {
    fn byte(&mut self) -> u8 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 >> 24) as u8
    }

    fn nonzero(&mut self) -> u8 {
        self.byte().max(1)
    }
}
