//! The client against the real device core in memory: replies, refusals,
//! retransmission, runs checked against the preview, stop, silence,
//! disconnect, and another protocol version.

mod support;

use std::time::Duration;

use helmsman_host::client::{Client, Error, LinkError, Options, Stopped};
use helmsman_host::gait;
use helmsman_host::preview;
use helmsman_host::run::{run_program, Outcome, RunError, RunOptions};
use helmsman_protocol::{
    frame, Axis, DeviceMessage, Fault, HostMessage, NackReason, State, Waveform, MAX_FRAME_LEN,
};
use support::{memory_device, Knobs};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

/// What a scripted device does after a reply.
enum Then {
    /// Goes on answering.
    Listen,
    /// Hangs up.
    HangUp,
}

/// A device scripted by `answer` on the far end of an in-memory stream:
/// every host frame it decodes is answered with the frame `answer` encodes
/// for its sequence number and message into the buffer (its length is
/// returned), until `answer` says to hang up or the host closes.
fn scripted_device(
    far: tokio::io::DuplexStream,
    mut answer: impl FnMut(u16, &HostMessage, &mut [u8]) -> (usize, Then) + Send + 'static,
) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let (mut rd, mut wr) = tokio::io::split(far);
        let mut d = frame::Decoder::new();
        let mut buf = [0u8; 256];
        while let Ok(n @ 1..) = rd.read(&mut buf).await {
            for &b in &buf[..n] {
                if let Some(Ok(f)) = d.push::<HostMessage>(b) {
                    let mut wire = [0u8; MAX_FRAME_LEN];
                    let (len, then) = answer(f.seq, &f.message, &mut wire);
                    wr.write_all(&wire[..len]).await.unwrap();
                    if let Then::HangUp = then {
                        return;
                    }
                }
            }
        }
    })
}

/// The `Info` of a device core with the tests' configuration.
fn device_info() -> helmsman_protocol::Info {
    helmsman_firmware::Device::<4>::new(
        support::config(),
        helmsman_firmware::Identity {
            firmware: "x",
            version: "0",
            capabilities: 0,
        },
    )
    .info()
}

fn fast() -> Options {
    Options {
        timeout: Duration::from_millis(150),
        retries: 3,
        heartbeat: None,
        silence: Duration::from_millis(600),
        keeps_fields: true,
    }
}

#[tokio::test]
async fn hello_gives_the_device_info() {
    let client = Client::connect(memory_device(Knobs::default()), fast())
        .await
        .unwrap();
    let info = client.info();
    assert_eq!(info.firmware.as_str(), "helmsman-test");
    assert_eq!(info.tick_hz, support::TICK_HZ);
    assert_eq!(info.limits_mt, [30.0, 25.0, 15.0]);
    assert!(client.ping().await.is_ok());
    assert_eq!(client.status().await.unwrap().state, State::Idle);
}

#[tokio::test]
async fn fields_just_under_the_limits_are_accepted_and_just_over_refused_with_the_limit() {
    let client = Client::connect(memory_device(Knobs::default()), fast())
        .await
        .unwrap();
    for (axis, ok, over, limit) in [
        (Axis::X, 29.9, 30.1, 30.0),
        (Axis::Y, 24.9, 25.1, 25.0),
        (Axis::Z, 14.9, 15.1, 15.0),
    ] {
        let mut mt = [0.0; 3];
        mt[axis.index()] = ok;
        client.set_fields(mt).await.unwrap();
        mt[axis.index()] = over;
        match client.set_fields(mt).await {
            Err(Error::Rejected(NackReason::LimitExceeded {
                axis: a, limit_mt, ..
            })) => {
                assert_eq!((a, limit_mt), (axis, limit));
            }
            other => panic!("{axis}: {other:?}"),
        }
        // Sent anyway, bypassing the host's check, the device refuses too.
        let mut axes = [Waveform::ZERO; 3];
        axes[axis.index()] = Waveform::constant(over);
        match client.command(HostMessage::SetWaveforms { axes }).await {
            Err(Error::Refused(NackReason::LimitExceeded { axis: a, .. })) => assert_eq!(a, axis),
            other => panic!("{axis}: {other:?}"),
        }
    }
    client.stop().await.unwrap();
}

#[tokio::test]
async fn lost_frames_are_retransmitted_and_executed_once() {
    let knobs = Knobs {
        drop_once: vec!["Hello", "ProgramCommit"],
        ..Knobs::default()
    };
    let seen = knobs.seen.clone();
    let client = Client::connect(memory_device(knobs), fast()).await.unwrap();
    let p = gait::parse_str("[[step]]\nduration = \"0.1 s\"\ny = \"5 mT\"\n", "t").unwrap();
    client.upload(7, &p.segments).await.unwrap();
    let seen = seen.lock().unwrap().clone();
    let commits = seen.iter().filter(|k| *k == "ProgramCommit").count();
    assert_eq!(commits, 1, "{seen:?}");
    assert!(seen.contains(&"Hello".to_owned()));
}

#[tokio::test]
async fn a_run_records_exactly_the_previewed_setpoints() {
    let text = r#"
[[step]]
duration = "0.3 s"
y = { from = "0 mT", to = "20 mT" }
[[step]]
duration = "0.4 s"
y = { square = "10 mT", frequency = "5 Hz" }
z = { square = "10 mT", frequency = "5 Hz", phase = "180 deg" }
"#;
    let program = gait::parse_str(text, "t").unwrap();
    let client = Client::connect(memory_device(Knobs::default()), fast())
        .await
        .unwrap();
    let rate = 250u16;
    let options = RunOptions {
        telemetry_hz: rate,
        ..RunOptions::default()
    };
    let report = run_program(&client, &program, &options, &mut (), std::future::pending())
        .await
        .unwrap();
    assert_eq!(report.outcome, Outcome::Completed);
    let rows = preview::preview(&program, support::config(), None).unwrap();
    let mut compared = 0;
    for s in &report.samples {
        let k = s.telemetry.tick as i64 - report.start_tick as i64;
        if k < 0 {
            assert_eq!(s.telemetry.setpoint_mt, [0.0; 3]);
            continue;
        }
        if let Some(row) = rows.get(k as usize) {
            assert_eq!(s.telemetry.setpoint_mt, row.setpoint_mt, "tick {k}");
            compared += 1;
        }
    }
    // Every sample of the 0.7 s program (plus ramp-down) at the asked rate
    // was compared, give or take the ones the device reported lost.
    let expected = rows.len() as f64 * rate as f64 / support::TICK_HZ as f64;
    assert!(
        compared as f64 + report.lost_samples as f64 >= 0.9 * expected,
        "{compared} compared, {} lost, {expected} expected",
        report.lost_samples
    );
    assert_eq!(report.samples.last().unwrap().telemetry.state, State::Idle);
}

/// A caller that takes the samples as they come (the CLI, which writes
/// and draws them) asks the report to keep none: the run is the same and
/// every sample still reaches the callback.
#[tokio::test]
async fn a_run_that_keeps_no_samples_still_hands_each_to_its_progress() {
    struct Count(usize, Option<State>);
    impl helmsman_host::run::Progress for Count {
        fn sample(&mut self, s: &helmsman_host::run::Sample, _: f64) {
            self.0 += 1;
            self.1 = Some(s.telemetry.state);
        }
    }
    let program = gait::parse_str("[[step]]\nduration = \"0.3 s\"\ny = \"5 mT\"\n", "t").unwrap();
    let client = Client::connect(memory_device(Knobs::default()), fast())
        .await
        .unwrap();
    let options = RunOptions {
        keep_samples: false,
        ..RunOptions::default()
    };
    let mut count = Count(0, None);
    let report = run_program(
        &client,
        &program,
        &options,
        &mut count,
        std::future::pending(),
    )
    .await
    .unwrap();
    assert_eq!(report.outcome, Outcome::Completed);
    assert!(report.samples.is_empty());
    // 0.3 s at the default 100 Hz, and the ramp-down after it.
    assert!(count.0 >= 25, "{}", count.0);
    assert_eq!(count.1, Some(State::Idle));
}

#[tokio::test]
async fn a_stop_ramps_down_before_the_run_returns() {
    let program = gait::parse_str("[[step]]\nduration = \"5 s\"\nx = \"20 mT\"\n", "t").unwrap();
    let client = Client::connect(memory_device(Knobs::default()), fast())
        .await
        .unwrap();
    let stop = tokio::time::sleep(Duration::from_millis(400));
    let report = run_program(&client, &program, &RunOptions::default(), &mut (), stop)
        .await
        .unwrap();
    assert_eq!(report.outcome, Outcome::Stopped);
    let last = report.samples.last().unwrap();
    assert_eq!(last.telemetry.state, State::Idle);
    assert_eq!(last.telemetry.setpoint_mt, [0.0; 3]);
    assert!(report
        .samples
        .iter()
        .any(|s| s.telemetry.setpoint_mt[0] > 10.0));
    let status = client.status().await.unwrap();
    assert_eq!(status.state, State::Idle);
}

#[tokio::test]
async fn a_device_that_goes_silent_mid_run_fails_the_link() {
    let knobs = Knobs {
        silent_after: Some(Duration::from_millis(500)),
        ..Knobs::default()
    };
    let program = gait::parse_str("[[step]]\nduration = \"5 s\"\nx = \"5 mT\"\n", "t").unwrap();
    let client = Client::connect(memory_device(knobs), fast()).await.unwrap();
    let err = run_program(
        &client,
        &program,
        &RunOptions::default(),
        &mut (),
        std::future::pending(),
    )
    .await
    .unwrap_err();
    match err {
        RunError::Client(Error::Link(LinkError::Silent(_) | LinkError::Timeout { .. })) => {}
        other => panic!("{other:?}"),
    }
}

#[tokio::test]
async fn a_closed_stream_is_a_disconnect() {
    let (near, far) = tokio::io::duplex(4096);
    // Answer Hello like a device, then hang up.
    let device = scripted_device(far, |seq, _, wire| {
        let info = DeviceMessage::Info(device_info());
        (frame::encode(seq, &info, wire).unwrap(), Then::HangUp)
    });
    let client = Client::connect(near, fast()).await.unwrap();
    device.await.unwrap();
    match client.closed().await {
        LinkError::Disconnected(_) => {}
        other => panic!("{other:?}"),
    }
    assert!(client.link_error().is_some());
    // A receiver taken after the end sees nothing more, and says so.
    let mut events = client.events();
    assert!(events.try_recv().is_err());
    assert!(matches!(
        client.ping().await,
        Err(Error::Link(LinkError::Disconnected(_)))
    ));
}

#[tokio::test]
async fn a_device_of_another_protocol_version_is_named() {
    // A device one protocol version ahead of this host.
    const OTHER: u8 = helmsman_protocol::PROTOCOL_VERSION + 1;
    let (near, far) = tokio::io::duplex(4096);
    scripted_device(far, |seq, _, wire| {
        let reply = DeviceMessage::Nack(NackReason::VersionMismatch { device: OTHER });
        let n = frame::encode_versioned(OTHER, seq, &reply, wire).unwrap();
        (n, Then::Listen)
    });
    match Client::connect(near, fast()).await {
        Err(Error::VersionMismatch { device, host })
            if device == OTHER && host == helmsman_protocol::PROTOCOL_VERSION => {}
        other => panic!("{:?}", other.map(|_| ())),
    }
}

/// A device whose `Info` carries a coil constant that is not finite and
/// positive is refused with an error naming the field and the axis, for
/// each kind of bad value; the host neither panics nor connects.
#[tokio::test]
async fn a_bad_coil_constant_in_info_is_refused_by_name() {
    for (axis, bad) in [(0, f32::NAN), (1, 0.0), (2, -2.0), (1, f32::INFINITY)] {
        let (near, far) = tokio::io::duplex(4096);
        scripted_device(far, move |seq, _, wire| {
            let mut info = device_info();
            info.field_per_current_mt_per_a[axis] = bad;
            let n = frame::encode(seq, &DeviceMessage::Info(info), wire).unwrap();
            (n, Then::Listen)
        });
        let name = format!("field_per_current_mt_per_a[{}]", ["x", "y", "z"][axis]);
        match Client::connect(near, fast()).await {
            Err(e @ Error::InvalidInfo { .. }) => {
                let text = e.to_string();
                assert!(text.contains(&name), "{text}");
                assert!(text.contains("finite and positive"), "{text}");
            }
            other => panic!("{bad} on {axis}: {:?}", other.map(|_| ())),
        }
    }
}

#[tokio::test]
async fn no_answer_at_all_is_a_timeout_after_retries() {
    let (near, _far) = tokio::io::duplex(4096);
    match Client::connect(near, fast()).await {
        Err(Error::Link(LinkError::Timeout {
            request: "Hello",
            attempts: 4,
            ..
        })) => {}
        other => panic!("{:?}", other.map(|_| ())),
    }
}

/// `helmsman estop`'s path: the emergency stop goes out before `Hello`
/// (nothing to wait for first), and a device of another protocol version,
/// which executes it and answers `Ack` in its own version, counts as
/// stopped.
#[tokio::test]
async fn an_emergency_stop_first_reaches_a_device_of_another_version() {
    const OTHER: u8 = helmsman_protocol::PROTOCOL_VERSION + 1;
    let (near, far) = tokio::io::duplex(4096);
    let (seen_tx, mut seen) = tokio::sync::mpsc::unbounded_channel();
    scripted_device(far, move |seq, message, wire| {
        let _ = seen_tx.send(message.clone());
        let reply = match message {
            HostMessage::EmergencyStop => DeviceMessage::Ack,
            _ => DeviceMessage::Nack(NackReason::VersionMismatch { device: OTHER }),
        };
        (
            frame::encode_versioned(OTHER, seq, &reply, wire).unwrap(),
            Then::Listen,
        )
    });
    match Client::emergency_stop_first(near, fast()).await {
        Ok(Stopped::OtherVersion(v)) => assert_eq!(v, OTHER),
        Ok(Stopped::ThisVersion(_)) => panic!("stopped as this version"),
        Err(e) => panic!("{e}"),
    }
    assert_eq!(seen.recv().await, Some(HostMessage::EmergencyStop));
    assert!(seen.try_recv().is_err(), "nothing else was sent");
}

/// A device of another version that refuses the stop (firmware from before
/// emergency stops were taken from any version) is a version error, not a
/// stop.
#[tokio::test]
async fn an_emergency_stop_refused_by_another_version_is_a_version_error() {
    const OTHER: u8 = helmsman_protocol::PROTOCOL_VERSION - 1;
    let (near, far) = tokio::io::duplex(4096);
    scripted_device(far, |seq, _, wire| {
        let reply = DeviceMessage::Nack(NackReason::VersionMismatch { device: OTHER });
        (
            frame::encode_versioned(OTHER, seq, &reply, wire).unwrap(),
            Then::Listen,
        )
    });
    match Client::emergency_stop_first(near, fast()).await {
        Err(Error::VersionMismatch { device, .. }) => assert_eq!(device, OTHER),
        Ok(_) => panic!("counted as stopped"),
        Err(e) => panic!("{e}"),
    }
}

/// The device core of this version: stopped at once, then a session on
/// the same stream sees the latched fault and a zero setpoint.
#[tokio::test]
async fn an_emergency_stop_first_then_a_session_on_this_version() {
    let Stopped::ThisVersion(client) =
        Client::emergency_stop_first(memory_device(Knobs::default()), fast())
            .await
            .unwrap()
    else {
        panic!("another version")
    };
    let s = client.status().await.unwrap();
    assert_eq!(s.state, State::Faulted);
    assert_eq!(s.setpoint_mt, [0.0; 3]);
    assert_eq!(s.fault.map(|r| r.fault), Some(Fault::EmergencyStop));
}

/// Polls the status for `for_ms` after setting 2 mT on x, as a progress
/// display or a status loop does; returns the fault latched, if any, and
/// the kinds of the frames the device saw.
async fn hold_and_poll(keeps_fields: bool, for_ms: u64) -> (Option<Fault>, Vec<String>) {
    let knobs = Knobs::default();
    let seen = knobs.seen.clone();
    let options = Options {
        keeps_fields,
        ..fast()
    };
    let client = Client::connect(memory_device(knobs), options)
        .await
        .unwrap();
    client.set_fields([2.0, 0.0, 0.0]).await.unwrap();
    let until = std::time::Instant::now() + Duration::from_millis(for_ms);
    let mut fault = None;
    while std::time::Instant::now() < until && fault.is_none() {
        fault = client.status().await.unwrap().fault.map(|r| r.fault);
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let seen = seen.lock().unwrap().clone();
    (fault, seen)
}

#[tokio::test]
async fn a_client_that_polls_the_status_keeps_its_field_with_heartbeats() {
    // The device's watchdog is 500 ms; status requests do not feed it.
    let (fault, seen) = hold_and_poll(true, 1_500).await;
    assert_eq!(fault, None);
    let beats = seen.iter().filter(|k| *k == "Heartbeat").count();
    // A third of the watchdog between heartbeats: about nine in 1.5 s.
    assert!(beats >= 5, "{beats} heartbeats among {seen:?}");
}

#[tokio::test]
async fn a_watching_client_does_not_keep_on_a_field_it_only_looks_at() {
    let (fault, seen) = hold_and_poll(false, 3_000).await;
    assert_eq!(fault, Some(Fault::LinkLost));
    assert!(!seen.iter().any(|k| k == "Heartbeat"), "{seen:?}");
}
