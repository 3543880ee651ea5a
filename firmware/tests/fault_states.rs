//! One state for mode and fault: every fault zeroes the output and latches
//! in every state (the link-loss ramp included), the first fault's record is
//! kept and later ones counted, stops run whatever their sequence number,
//! and the drivers are disabled from the tick a fault or a stop happens.

mod common;

use common::Rig;
use helmsman_firmware::{Config, Output};
use helmsman_protocol::{
    Axis, DeviceMessage as D, Fault, HostMessage as H, NackReason, State, Status, Waveform,
};

fn hold(x: f32, y: f32, z: f32) -> H {
    H::SetWaveforms {
        axes: [
            Waveform::constant(x),
            Waveform::constant(y),
            Waveform::constant(z),
        ],
    }
}

fn status(rig: &mut Rig) -> Status {
    match rig.ask(&H::GetStatus) {
        D::Status(s) => s,
        other => panic!("{other:?}"),
    }
}

/// A rig holding 30 mT on x whose link has lapsed: `LinkLost` latched and
/// the ramp down under way, 100 ticks in.
fn ramping_after_link_loss() -> Rig {
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.ask(&hold(30.0, 0.0, 0.0)), D::Ack);
    while rig.dev.fault().is_none() {
        rig.tick();
        assert!(rig.now < 10_000, "the watchdog never fired");
    }
    assert_eq!(rig.dev.fault().map(|r| r.fault), Some(Fault::LinkLost));
    rig.run(100);
    assert_eq!(rig.dev.state(), State::RampingDown);
    assert!(rig.last.setpoint_mt[0] > 20.0, "{:?}", rig.last);
    rig
}

fn is_zero(out: &Output) -> bool {
    out.setpoint_mt == [0.0; 3] && out.current_ref_a == [0.0; 3] && out.voltage_v == [0.0; 3]
}

#[test]
fn an_overcurrent_during_the_link_loss_ramp_zeroes_at_once() {
    let mut rig = ramping_after_link_loss();
    let link_lost = rig.dev.fault();
    // 25 A on x: past the 18 A trip. Zero on this very tick, and from then on.
    let out = rig.dev.tick(rig.now, [25.0, 0.0, 0.0]);
    assert!(is_zero(&out), "{out:?}");
    for n in 1..600 {
        let out = rig.dev.tick(rig.now + n, [25.0, 0.0, 0.0]);
        assert!(is_zero(&out), "tick {n}: {out:?}");
    }
    assert_eq!(rig.dev.state(), State::Faulted);
    // The first fault is the one reported.
    assert_eq!(rig.dev.fault(), link_lost);
}

#[test]
fn a_non_finite_reading_during_the_link_loss_ramp_zeroes_at_once() {
    for reading in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
        let mut rig = ramping_after_link_loss();
        let out = rig.dev.tick(rig.now, [reading, 0.0, 0.0]);
        assert!(is_zero(&out), "{reading}: {out:?}");
        for n in 1..600 {
            let out = rig.dev.tick(rig.now + n, [0.0; 3]);
            assert!(is_zero(&out), "{reading}, tick {n}: {out:?}");
        }
        assert_eq!(rig.dev.state(), State::Faulted);
        assert_eq!(rig.dev.fault().map(|r| r.fault), Some(Fault::LinkLost));
    }
}

#[test]
fn an_emergency_stop_under_a_repeated_number_is_executed() {
    let mut rig = Rig::new(Config::default());
    assert!(matches!(
        rig.ask(&H::Hello {
            version: helmsman_protocol::PROTOCOL_VERSION
        }),
        D::Info(_)
    ));
    let seq = rig.send(&hold(10.0, 0.0, 0.0));
    rig.drain();
    rig.run(400);
    assert_eq!(rig.last.setpoint_mt[0], 10.0);
    rig.send_seq(seq, &H::EmergencyStop);
    let f = rig.drain();
    assert_eq!((f[0].seq, &f[0].message), (seq, &D::Ack));
    assert!(f
        .iter()
        .any(|f| matches!(f.message, D::Fault(r) if r.fault == Fault::EmergencyStop)));
    let out = rig.tick();
    assert!(is_zero(&out), "{out:?}");
    assert_eq!(rig.dev.state(), State::Faulted);
    assert_eq!(rig.dev.fault().map(|r| r.fault), Some(Fault::EmergencyStop));
}

#[test]
fn a_stop_under_a_repeated_number_is_executed() {
    let mut rig = Rig::new(Config::default());
    let seq = rig.send(&hold(10.0, 0.0, 0.0));
    rig.drain();
    rig.run(400);
    rig.send_seq(seq, &H::Stop);
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(400);
    assert_eq!(rig.dev.state(), State::Idle);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    // A second copy is harmless, and still answered.
    rig.send_seq(seq, &H::Stop);
    assert_eq!(rig.drain()[0].message, D::Ack);
    assert_eq!(rig.dev.state(), State::Idle);
}

#[test]
fn a_stop_under_a_repeated_number_keeps_the_older_record() {
    // The stop does not replace the record of the frame it shares a
    // number with: a late copy of that frame is still answered, not run.
    let mut rig = Rig::new(Config::default());
    let seq = rig.send(&hold(10.0, 0.0, 0.0));
    rig.drain();
    rig.run(400);
    rig.send_seq(seq, &H::Stop);
    rig.drain();
    rig.run(400);
    assert_eq!(rig.dev.state(), State::Idle);
    rig.send_seq(seq, &hold(10.0, 0.0, 0.0));
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(400);
    assert_eq!(rig.dev.state(), State::Idle);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
}

#[test]
fn the_drivers_are_enabled_only_while_the_loop_drives() {
    let mut rig = Rig::new(Config::default());
    // Power-on and idle: off.
    assert!(!rig.tick().drivers_enabled);
    rig.run(100);
    assert!(!rig.last.drivers_enabled);
    // Holding: on from the first tick that drives.
    assert_eq!(rig.ask(&hold(10.0, 0.0, 0.0)), D::Ack);
    assert!(rig.tick().drivers_enabled);
    rig.run(400);
    assert!(rig.last.drivers_enabled);
    // Stop: on during the ramp, off once idle at zero.
    assert_eq!(rig.ask(&H::Stop), D::Ack);
    assert!(rig.tick().drivers_enabled);
    rig.run(400);
    assert_eq!(rig.dev.state(), State::Idle);
    assert!(!rig.last.drivers_enabled);
}

#[test]
fn an_emergency_stop_disables_the_drivers_on_the_next_tick() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.ask(&hold(10.0, 5.0, 0.0)), D::Ack);
    rig.run(400);
    assert!(rig.last.drivers_enabled);
    assert_eq!(rig.ask(&H::EmergencyStop), D::Ack);
    let out = rig.tick();
    assert!(!out.drivers_enabled && is_zero(&out), "{out:?}");
    rig.run(1_000);
    assert!(!rig.last.drivers_enabled);
    // Cleared: still off (idle) until a field is asked for.
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    assert!(!rig.tick().drivers_enabled);
    assert_eq!(rig.ask(&hold(1.0, 0.0, 0.0)), D::Ack);
    assert!(rig.tick().drivers_enabled);
}

#[test]
fn a_fault_disables_the_drivers_on_its_own_tick() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.ask(&hold(0.0, 10.0, 0.0)), D::Ack);
    rig.run(400);
    let out = rig.dev.tick(rig.now, [0.0, 16.0, 0.0]);
    assert!(!out.drivers_enabled && is_zero(&out), "{out:?}");
    assert_eq!(
        rig.dev.fault().map(|r| r.fault),
        Some(Fault::Overcurrent { axis: Axis::Y })
    );
}

#[test]
fn the_link_loss_ramp_drives_then_disables() {
    let mut rig = ramping_after_link_loss();
    assert!(rig.last.drivers_enabled, "the ramp needs the drivers");
    rig.run(1_000);
    assert_eq!(rig.dev.state(), State::Faulted);
    assert!(!rig.last.drivers_enabled);
    assert!(is_zero(&rig.last));
}

#[test]
fn later_faults_are_counted_and_the_first_record_kept() {
    let mut rig = ramping_after_link_loss();
    let first = rig.dev.fault();
    rig.dev.tick(rig.now, [25.0, 0.0, 0.0]);
    rig.now += 1;
    assert_eq!(rig.ask(&H::EmergencyStop), D::Ack);
    let st = status(&mut rig);
    assert_eq!((st.fault, st.state), (first, State::Faulted));
    assert_eq!(st.further_faults, 2);
    // Only the first fault sent an event.
    let events = rig.drain();
    assert!(!events.iter().any(|f| matches!(f.message, D::Fault(_))));
    // Field commands are refused with the first fault; ClearFault forgets
    // the count.
    assert_eq!(
        rig.ask(&hold(1.0, 0.0, 0.0)),
        D::Nack(NackReason::Faulted {
            fault: Fault::LinkLost
        })
    );
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    let st = status(&mut rig);
    assert_eq!(
        (st.fault, st.further_faults, st.state),
        (None, 0, State::Idle)
    );
}

#[test]
fn clear_fault_during_the_link_loss_ramp_lets_the_ramp_finish() {
    let mut rig = ramping_after_link_loss();
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    assert_eq!(rig.dev.fault(), None);
    let out = rig.tick();
    assert!(out.drivers_enabled && out.setpoint_mt[0] > 0.0, "{out:?}");
    assert_eq!(rig.dev.state(), State::RampingDown);
    rig.run(1_000);
    assert_eq!(rig.dev.state(), State::Idle);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
}

#[test]
fn a_tick_backlog_past_the_bound_latches_tick_overrun() {
    let mut rig = Rig::new(Config::default());
    assert_eq!(rig.dev.config().max_tick_backlog, 2);
    assert_eq!(rig.ask(&hold(10.0, 0.0, 0.0)), D::Ack);
    rig.run(400);
    // At the bound: tolerated, and reported.
    rig.dev.note_timing(2);
    rig.tick();
    rig.dev.note_timing(1);
    rig.tick();
    rig.dev.note_timing(0);
    rig.tick();
    let st = status(&mut rig);
    assert_eq!((st.tick_backlog, st.worst_tick_backlog), (0, 2));
    assert_eq!(st.fault, None);
    // The worst is since the last GetStatus.
    let st = status(&mut rig);
    assert_eq!(st.worst_tick_backlog, 0);
    // Past the bound: zero, drivers off, latched on that tick.
    rig.dev.note_timing(3);
    let at = rig.now;
    let out = rig.tick();
    assert!(!out.drivers_enabled && is_zero(&out), "{out:?}");
    let st = status(&mut rig);
    assert_eq!(
        st.fault.map(|r| (r.fault, r.tick)),
        Some((Fault::TickOverrun, at))
    );
    assert_eq!(st.worst_tick_backlog, 3);
}

#[test]
fn an_unbounded_backlog_never_faults() {
    let mut rig = Rig::new(Config {
        max_tick_backlog: u32::MAX,
        ..Config::default()
    });
    assert_eq!(rig.ask(&hold(10.0, 0.0, 0.0)), D::Ack);
    rig.dev.note_timing(u32::MAX);
    rig.run(10);
    assert_eq!(rig.dev.fault(), None);
    assert_eq!(status(&mut rig).tick_backlog, u32::MAX);
}

#[test]
fn the_receive_counters_are_reported() {
    let mut rig = Rig::new(Config::default());
    rig.dev.note_link_errors(3, 7);
    let st = status(&mut rig);
    assert_eq!((st.rx_overflows, st.rx_errors), (3, 7));
    rig.dev.note_link_errors(4, 9);
    let st = status(&mut rig);
    assert_eq!((st.rx_overflows, st.rx_errors), (4, 9));
}

/// The NUCLEO-F446RE's sensing: saturates at 16.5 A on every axis.
fn nucleo_like() -> Config {
    Config {
        sense_range_a: [16.5; 3],
        ..Config::default()
    }
}

#[test]
fn a_saturated_reading_trips_the_overcurrent_while_holding() {
    let mut rig = Rig::new(nucleo_like());
    let limit = rig.dev.config().limits_mt[0];
    assert!(limit < 30.0, "{limit}");
    assert_eq!(rig.ask(&hold(limit, 0.0, 0.0)), D::Ack);
    rig.run(1_000);
    assert_eq!(rig.dev.fault(), None, "the limit is held without a trip");
    // A driver fault drives the current past the sensing range: the
    // reading sticks at 16.5 A, which is past the lowered trip.
    let out = rig.dev.tick(rig.now, [16.5, 0.0, 0.0]);
    assert!(is_zero(&out) && !out.drivers_enabled, "{out:?}");
    assert_eq!(
        rig.dev.fault().map(|r| r.fault),
        Some(Fault::Overcurrent { axis: Axis::X })
    );
}

#[test]
fn a_saturated_reading_trips_the_overcurrent_while_idle() {
    // Idle, the tracking check is off; the overcurrent check must still
    // see a current the device is not commanding.
    let mut rig = Rig::new(nucleo_like());
    rig.run(10);
    rig.dev.tick(rig.now, [-16.5, 0.0, 0.0]);
    assert_eq!(
        rig.dev.fault().map(|r| r.fault),
        Some(Fault::Overcurrent { axis: Axis::X })
    );
}

#[test]
fn repeated_stops_do_not_crowd_out_the_record() {
    // Four frames recorded; stops under the last one's number, however
    // many, leave all four in the record, so a late copy of the first is
    // still answered rather than run.
    let mut rig = Rig::new(Config::default());
    let first = rig.send(&hold(1.0, 0.0, 0.0));
    rig.send(&hold(2.0, 0.0, 0.0));
    rig.send(&hold(3.0, 0.0, 0.0));
    let last = rig.send(&hold(4.0, 0.0, 0.0));
    for _ in 0..3 {
        rig.send_seq(last, &H::Stop);
    }
    rig.drain();
    rig.run(400);
    assert_eq!(rig.dev.state(), State::Idle);
    rig.send_seq(first, &hold(1.0, 0.0, 0.0));
    assert_eq!(rig.drain()[0].message, D::Ack);
    rig.run(100);
    assert_eq!(rig.dev.state(), State::Idle, "the late copy was run");
}
