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
            fn an_emergency_stop_of_another_version_is_executed() {
                run::<$backend>(super::an_emergency_stop_of_another_version_is_executed);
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

            #[test]
            fn malformed_frames_are_told_from_unknown_and_change_nothing() {
                run::<$backend>(super::malformed_frames_are_told_from_unknown_and_change_nothing);
            }

            #[test]
            fn the_replay_window_keeps_refusals_and_hello_always_runs() {
                run::<$backend>(super::the_replay_window_keeps_refusals_and_hello_always_runs);
            }

            #[test]
            fn a_refused_hello_leaves_the_replay_window() {
                run::<$backend>(super::a_refused_hello_leaves_the_replay_window);
            }

            #[test]
            fn clear_fault_without_a_fault_stop_and_a_programs_end() {
                run::<$backend>(super::clear_fault_without_a_fault_stop_and_a_programs_end);
            }

            #[test]
            fn a_step_is_slewed_and_telemetry_counts_from_zero() {
                run::<$backend>(super::a_step_is_slewed_and_telemetry_counts_from_zero);
            }

            #[test]
            fn an_all_zero_hold_is_watched_by_the_link_watchdog() {
                run::<$backend>(super::an_all_zero_hold_is_watched_by_the_link_watchdog);
            }

            #[test]
            fn a_held_field_is_its_current_times_the_coil_constant() {
                run::<$backend>(super::a_held_field_is_its_current_times_the_coil_constant);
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
        let k = info.field_per_current_mt_per_a[axis.index()];
        ensure!(
            k.is_finite() && k > 0.0,
            "axis {axis} coil constant {k} mT/A is not finite and positive"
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
    // `expected` is what ProgramBegin announced, `computed` what arrived.
    ensure!(
        reason
            == NackReason::ChecksumMismatch {
                expected: program_checksum(&program) ^ 1,
                computed: program_checksum(&program),
            },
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

/// §2: an emergency stop is the same one-byte payload in every version and
/// is executed whatever the frame's version; every other frame of another
/// version is refused and changes nothing.
fn an_emergency_stop_of_another_version_is_executed(s: &mut Session) -> Result<()> {
    let target = [6.0, 0.0, 0.0];
    s.client.command(&HostMessage::SetWaveforms {
        axes: target.map(Waveform::constant),
    })?;
    wait_for(s, "the held field", |st| {
        st.state == State::Holding && close(st.setpoint_mt, target, 0.05)
    })?;
    let old = PROTOCOL_VERSION - 1;
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut send_old = |s: &mut Session, message: &HostMessage| -> Result<DeviceMessage> {
        let seq = s.client.next_seq().wrapping_add(200);
        let n =
            encode_versioned(old, seq, message, &mut wire).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        s.client.send_raw(&wire[..n])?;
        s.client.reply_to(seq, Duration::from_secs(2))
    };
    let reply = send_old(s, &HostMessage::Stop)?;
    ensure!(
        matches!(
            reply,
            DeviceMessage::Nack(NackReason::VersionMismatch { .. })
        ),
        "a version-{old} Stop was answered with {reply:?}"
    );
    let status = s.client.status()?;
    ensure!(
        status.state == State::Holding,
        "a refused version-{old} Stop changed the device: {status:?}"
    );
    let reply = send_old(s, &HostMessage::EmergencyStop)?;
    ensure!(
        reply == DeviceMessage::Ack,
        "a version-{old} EmergencyStop was answered with {reply:?}"
    );
    let status = s.client.status()?;
    ensure!(
        status.state == State::Faulted
            && status.setpoint_mt == [0.0; 3]
            && matches!(status.fault, Some(r) if r.fault == Fault::EmergencyStop),
        "after a version-{old} EmergencyStop: {status:?}"
    );
    s.client.command(&HostMessage::ClearFault)?;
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
    // Everything else is answered as usual, and changes nothing: Ping,
    // Heartbeat, Stop, a second EmergencyStop, Subscribe, and an upload.
    for m in [
        HostMessage::Ping,
        HostMessage::Heartbeat,
        HostMessage::Stop,
        HostMessage::EmergencyStop,
        HostMessage::Subscribe { rate_hz: 0 },
    ] {
        s.client
            .command(&m)
            .with_context(|| format!("{m:?} while faulted"))?;
    }
    s.client
        .upload(4, &program)
        .context("an upload while faulted")?;
    let status = s.client.status()?;
    ensure!(
        status.state == State::Faulted
            && status.setpoint_mt == [0.0; 3]
            && status.program == Some(4)
            && matches!(status.fault, Some(r) if r.fault == Fault::EmergencyStop),
        "after the requests answered while faulted: {status:?}"
    );

    s.client.command(&HostMessage::ClearFault)?;
    let status = s.client.status()?;
    ensure!(
        status.state == State::Idle && status.fault.is_none(),
        "after ClearFault: {status:?}"
    );
    s.client.command(&HostMessage::Run {
        id: 4,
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
    // The last frame that feeds the watchdog is a heartbeat, between two
    // status replies: the device's ticks before and after it.
    let fed_after = s.client.status()?.tick;
    s.client.command(&HostMessage::Heartbeat)?;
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
                if (t.tick as f64) < fed_after as f64 + watchdog_ticks - slack {
                    ensure!(
                        close(t.setpoint_mt, target, 0.05),
                        "the field changed before the watchdog timeout: tick {} \
                         ({} after the tick before the last heartbeat), {t:?}",
                        t.tick,
                        t.tick.saturating_sub(fed_after)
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

fn malformed_frames_are_told_from_unknown_and_change_nothing(s: &mut Session) -> Result<()> {
    let target = [10.0, 0.0, 0.0];
    s.client.command(&HostMessage::SetWaveforms {
        axes: target.map(Waveform::constant),
    })?;
    wait_for(s, "the field to be on", |st| {
        st.state == State::Holding && close(st.setpoint_mt, target, 0.0)
    })?;
    let malformed: [(&str, &[u8]); 5] = [
        ("a Hello without its version", &[0x00]),
        ("a Ping with a byte left over", &[0x01, 0x00]),
        (
            "a SetWaveforms cut after its first shape",
            &[0x02, 0x00, 0x00],
        ),
        ("a Run whose start kind does not exist", &[0x06, 0x07, 0x09]),
        ("a Subscribe whose rate varint never ends", &[0x0B, 0x80]),
    ];
    let base = s.client.next_seq().wrapping_add(1000);
    for (seq, (what, payload)) in (base..).zip(malformed) {
        s.client
            .send_raw(&raw_frame(PROTOCOL_VERSION, seq, payload))?;
        let reply = s.client.reply_to(seq, Duration::from_secs(2))?;
        ensure!(
            reply == DeviceMessage::Nack(NackReason::MalformedMessage),
            "{what} was answered with {reply:?}"
        );
    }
    // A kind past the last one is unknown, not malformed.
    let seq = base.wrapping_add(10);
    s.client
        .send_raw(&raw_frame(PROTOCOL_VERSION, seq, &[13]))?;
    let reply = s.client.reply_to(seq, Duration::from_secs(2))?;
    ensure!(
        reply == DeviceMessage::Nack(NackReason::UnknownMessage),
        "kind 13 was answered with {reply:?}"
    );

    // The frame limit is exact: a Ping padded to the largest raw frame
    // (252 bytes, 253 encoded, 254 on the wire) is intact and answered;
    // one raw byte more (254 encoded) is dropped without a word.
    let mut padded = vec![0xAAu8; 252 - 7];
    padded[0] = 0x01;
    let largest = raw_frame(PROTOCOL_VERSION, seq.wrapping_add(1), &padded);
    ensure!(largest.len() == MAX_FRAME_LEN, "{} bytes", largest.len());
    s.client.send_raw(&largest)?;
    let reply = s
        .client
        .reply_to(seq.wrapping_add(1), Duration::from_secs(2))?;
    ensure!(
        reply == DeviceMessage::Nack(NackReason::MalformedMessage),
        "the largest frame was answered with {reply:?}"
    );
    padded.push(0xAA);
    let over = raw_frame(PROTOCOL_VERSION, seq.wrapping_add(2), &padded);
    ensure!(over.len() == MAX_FRAME_LEN + 1, "{} bytes", over.len());
    s.client.send_raw(&over)?;
    let ping = s.client.request(&HostMessage::Ping)?;
    ensure!(
        ping == DeviceMessage::Ack,
        "Ping after an oversize frame: {ping:?}"
    );
    ensure!(
        s.client.stale_replies() == 0,
        "the oversize frame was answered"
    );

    // None of it changed the field, nor entered the replay window: a
    // request reusing a malformed frame's number is executed.
    let status = s.client.status()?;
    ensure!(
        status.state == State::Holding && status.setpoint_mt == target,
        "after the malformed frames: {status:?}"
    );
    let reply = s.client.request_with_seq(base, &HostMessage::Stop)?;
    ensure!(reply == DeviceMessage::Ack, "Stop: {reply:?}");
    wait_for(s, "idle after Stop", |st| st.state == State::Idle)?;
    Ok(())
}

fn the_replay_window_keeps_refusals_and_hello_always_runs(s: &mut Session) -> Result<()> {
    // A refused Run is in the window: after the program has arrived its
    // repeat gets the same refusal and runs nothing.
    let seq = s.client.next_seq().wrapping_add(500);
    let run = HostMessage::Run {
        id: 12,
        start: Start::Now,
    };
    let first = s.client.request_with_seq(seq, &run)?;
    ensure!(
        first == DeviceMessage::Nack(NackReason::NoProgram { id: 12 }),
        "Run without a program: {first:?}"
    );
    let program = [Segment {
        duration_us: 2_000_000,
        repeat: 1,
        axes: [Waveform::constant(3.0), Waveform::ZERO, Waveform::ZERO],
    }];
    // Begin, one segment, commit: three frames, so `seq` is still one of
    // the last four.
    s.client.upload(12, &program)?;
    let again = s.client.request_with_seq(seq, &run)?;
    ensure!(
        again == first,
        "the repeated Run after the upload: {again:?}"
    );
    let status = s.client.status()?;
    ensure!(
        status.state == State::Idle && status.program == Some(12),
        "the repeat ran: {status:?}"
    );

    // A frame of another version is not in the window: a request of this
    // version with its number is executed.
    let other_seq = seq.wrapping_add(1);
    let mut wire = [0u8; MAX_FRAME_LEN];
    let n = encode_versioned(
        PROTOCOL_VERSION.wrapping_add(1),
        other_seq,
        &HostMessage::GetStatus,
        &mut wire,
    )
    .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    s.client.send_raw(&wire[..n])?;
    let reply = s.client.reply_to(other_seq, Duration::from_secs(2))?;
    ensure!(
        matches!(
            reply,
            DeviceMessage::Nack(NackReason::VersionMismatch { .. })
        ),
        "the other version's frame: {reply:?}"
    );
    let reply = s
        .client
        .request_with_seq(other_seq, &HostMessage::GetStatus)?;
    ensure!(
        matches!(reply, DeviceMessage::Status(_)),
        "GetStatus reusing the other version's number: {reply:?}"
    );

    // Hello reusing a recent number is executed (Info, not the earlier
    // frame's Status) and empties the window: the refused Run's number is
    // then new, and runs the program.
    let hello = HostMessage::Hello {
        version: PROTOCOL_VERSION,
    };
    let reply = s.client.request_with_seq(other_seq, &hello)?;
    ensure!(
        reply == DeviceMessage::Info(s.info.clone()),
        "Hello reusing a recent number: {reply:?}"
    );
    let reply = s.client.request_with_seq(seq, &run)?;
    ensure!(reply == DeviceMessage::Ack, "Run after Hello: {reply:?}");
    wait_for(s, "the program to run", |st| st.state == State::Running)?;
    s.client.command(&HostMessage::Stop)?;
    Ok(())
}

fn a_refused_hello_leaves_the_replay_window(s: &mut Session) -> Result<()> {
    // A held field, stopped at once; then a Hello of another version, then
    // a late copy of the SetWaveforms. The refusal changes nothing, so the
    // copy is still one of the last four frames and is answered, not
    // executed: the field does not come back on.
    let hold_seq = s.client.next_seq().wrapping_add(900);
    let hold = HostMessage::SetWaveforms {
        axes: [Waveform::constant(5.0), Waveform::ZERO, Waveform::ZERO],
    };
    let first = s.client.request_with_seq(hold_seq, &hold)?;
    ensure!(first == DeviceMessage::Ack, "SetWaveforms: {first:?}");
    let stop = s
        .client
        .request_with_seq(hold_seq.wrapping_add(1), &HostMessage::Stop)?;
    ensure!(stop == DeviceMessage::Ack, "Stop: {stop:?}");
    let other = PROTOCOL_VERSION.wrapping_add(1);
    let hello = s.client.request_with_seq(
        hold_seq.wrapping_add(2),
        &HostMessage::Hello { version: other },
    )?;
    ensure!(
        matches!(
            hello,
            DeviceMessage::Nack(NackReason::VersionMismatch { .. })
        ),
        "Hello {{ version: {other} }}: {hello:?}"
    );
    let again = s.client.request_with_seq(hold_seq, &hold)?;
    ensure!(again == first, "the late copy: {again:?}");
    let idle = wait_for(s, "the stopped field to reach zero", |st| {
        st.state == State::Idle
    })?;
    ensure!(
        idle.setpoint_mt == [0.0; 3],
        "the late copy was executed: {idle:?}"
    );
    Ok(())
}

fn clear_fault_without_a_fault_stop_and_a_programs_end(s: &mut Session) -> Result<()> {
    // ClearFault with nothing latched changes nothing: a held field stays.
    let target = [10.0, 0.0, 0.0];
    s.client.command(&HostMessage::SetWaveforms {
        axes: target.map(Waveform::constant),
    })?;
    wait_for(s, "the field to be on", |st| {
        st.state == State::Holding && st.setpoint_mt == target
    })?;
    s.client.command(&HostMessage::ClearFault)?;
    let after = s.client.status()?;
    // At least a tenth of a second of device time later, still held.
    let until = after.tick + u64::from(s.info.tick_hz / 10);
    let later = wait_for(s, "a tenth of a second to pass", |st| st.tick >= until)?;
    for st in [&after, &later] {
        ensure!(
            st.state == State::Holding && st.setpoint_mt == target && st.fault.is_none(),
            "after ClearFault with no fault latched: {st:?}"
        );
    }

    // Stop ramps down under the slew limit to Idle; nothing else changes.
    s.client.command(&HostMessage::Stop)?;
    let first = s.client.status()?;
    ensure!(
        first.state == State::RampingDown || first.state == State::Idle,
        "after Stop: {first:?}"
    );
    wait_for(s, "idle after Stop", |st| {
        st.state == State::Idle && st.setpoint_mt == [0.0; 3]
    })?;

    // A program's end is a Stop: ramp down, Idle, the program still
    // stored, no segment.
    let program = [Segment {
        duration_us: 100_000,
        repeat: 2,
        axes: [Waveform::constant(4.0), Waveform::ZERO, Waveform::ZERO],
    }];
    s.client.upload(31, &program)?;
    s.client.command(&HostMessage::Run {
        id: 31,
        start: Start::Now,
    })?;
    let ended = wait_for(s, "the program to end", |st| {
        st.state == State::Idle && st.program == Some(31)
    })?;
    ensure!(
        ended.segment.is_none() && ended.setpoint_mt == [0.0; 3] && ended.fault.is_none(),
        "after the program's end: {ended:?}"
    );
    // And it can run again.
    s.client.command(&HostMessage::Run {
        id: 31,
        start: Start::Now,
    })?;
    s.client.command(&HostMessage::Stop)?;
    Ok(())
}

fn a_step_is_slewed_and_telemetry_counts_from_zero(s: &mut Session) -> Result<()> {
    // 20 mT on x from zero: a constant step, slewed. At 100 Hz telemetry
    // the ramp (40 ms at 500 mT/s) shows in several samples.
    let step = 20.0f32;
    let slew = s.info.slew_mt_per_s[0];
    let tick_hz = f64::from(s.info.tick_hz);
    s.client.command(&HostMessage::Subscribe { rate_hz: 100 })?;
    s.client.command(&HostMessage::SetWaveforms {
        axes: [Waveform::constant(step), Waveform::ZERO, Waveform::ZERO],
    })?;
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut samples: Vec<(u16, u64, f32)> = Vec::new();
    while samples.last().is_none_or(|&(_, _, x)| x < step) {
        let left = deadline.saturating_duration_since(Instant::now());
        ensure!(!left.is_zero(), "the step never completed: {samples:?}");
        match s.client.next_counted_event(left)? {
            Some((counter, DeviceMessage::Telemetry(t))) => {
                samples.push((counter, t.tick, t.setpoint_mt[0]))
            }
            Some(other) => bail!("unexpected event {other:?}"),
            None => {}
        }
    }
    s.client.command(&HostMessage::Subscribe { rate_hz: 0 })?;
    // The event counter starts at 0 and counts up by one per event.
    ensure!(samples[0].0 == 0, "the first event's counter: {samples:?}");
    for w in samples.windows(2) {
        ensure!(
            w[1].0 > w[0].0,
            "event counters not increasing: {samples:?}"
        );
        // The slewed setpoint, not the target: it moves no faster than
        // the slew limit between two samples.
        let dt = (w[1].1 - w[0].1) as f64 / tick_hz;
        let moved = f64::from(w[1].2 - w[0].2);
        ensure!(
            moved <= f64::from(slew) * dt + 1e-3,
            "{moved} mT in {dt} s between samples: {samples:?}"
        );
    }
    let between = samples
        .iter()
        .filter(|&&(_, _, x)| x > 0.0 && x < step)
        .count();
    ensure!(
        between >= 2,
        "only {between} samples on the way to the step: {samples:?}"
    );
    s.client.command(&HostMessage::Stop)?;
    Ok(())
}

fn an_all_zero_hold_is_watched_by_the_link_watchdog(s: &mut Session) -> Result<()> {
    // The command is the last frame that feeds the watchdog: the device's
    // ticks before and after it, from status replies (which do not feed it).
    let fed_after = s.client.status()?.tick;
    s.client.command(&HostMessage::SetWaveforms {
        axes: [Waveform::ZERO; 3],
    })?;
    let silent_from = s.client.status()?;
    ensure!(
        silent_from.state == State::Holding,
        "after an all-zero SetWaveforms: {silent_from:?}"
    );
    let wait = Duration::from_secs_f64(10.0 * f64::from(s.info.watchdog_ms) / 1000.0 + 5.0);
    let event = s.client.next_event(wait)?;
    let Some(DeviceMessage::Fault(record)) = event else {
        bail!("after {wait:?} of silence: {event:?}");
    };
    ensure!(record.fault == Fault::LinkLost, "fault: {record:?}");
    let watchdog_ticks = u64::from(s.info.watchdog_ms) * u64::from(s.info.tick_hz) / 1000;
    // The timeout counts device ticks from the command, received between
    // `fed_after` and `silent_from.tick`; 2 ms for the last reply's latency.
    let slack = u64::from(s.info.tick_hz) / 500 + 1;
    ensure!(
        record.tick > fed_after + watchdog_ticks
            && record.tick <= silent_from.tick + watchdog_ticks + slack,
        "LinkLost at tick {}, {} ticks after the tick before the command; the timeout is \
         {watchdog_ticks}",
        record.tick,
        record.tick.saturating_sub(fed_after)
    );
    let status = s.client.status()?;
    ensure!(
        status.state == State::Faulted && status.setpoint_mt == [0.0; 3],
        "after LinkLost: {status:?}"
    );
    s.client.command(&HostMessage::ClearFault)?;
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

fn a_held_field_is_its_current_times_the_coil_constant(s: &mut Session) -> Result<()> {
    // Constant fields of both signs, within every axis's limit; once the
    // slew has reached them and the current loop has settled, each axis's
    // current times its constant from `Info` is the setpoint, to within the
    // loop's steady-state error. A constant that is not the one the device
    // controls with (a wrong axis, a reciprocal) fails by far more.
    let target = [10.0f32, -8.0, 5.0];
    let k = s.info.field_per_current_mt_per_a;
    s.client.command(&HostMessage::SetWaveforms {
        axes: target.map(Waveform::constant),
    })?;
    let field = |st: &Status| -> [f32; 3] { std::array::from_fn(|i| st.current_a[i] * k[i]) };
    // 2 % of the field, or 0.05 mT near zero.
    let tolerance = |b: f32| 0.02 * b.abs() + 0.05;
    let settled = wait_for(s, "the held field to settle", |st| {
        st.state == State::Holding
            && close(st.setpoint_mt, target, 1e-4)
            && (0..3).all(|i| (field(st)[i] - target[i]).abs() <= tolerance(target[i]))
    });
    s.client.command(&HostMessage::Stop)?;
    settled.map_err(|e| anyhow::anyhow!("coil constants {k:?} mT/A: {e}"))?;
    Ok(())
}

/// Polls the status until `done` holds; fails after a generous deadline.
fn wait_for(s: &mut Session, what: &str, done: impl Fn(&Status) -> bool) -> Result<Status> {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut last = None;
    while Instant::now() < deadline {
        // A host that waits on what it commanded keeps the link: status
        // requests do not feed the watchdog (§4), a heartbeat does.
        s.client.command(&HostMessage::Heartbeat)?;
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
