//! Every safety path, and programs played through the whole device:
//! slew-limited transitions, Stop, emergency stop, the watchdog, each fault,
//! the current loop on an R-L plant, and the preview matching the device.

mod common;

use common::Rig;
use helmsman_firmware::preview::Preview;
use helmsman_firmware::{CoilParams, Config};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    Axis, DeviceMessage as D, Fault, FaultRecord, HostMessage as H, NackReason, Segment, Start,
    State, Waveform, PROTOCOL_VERSION,
};

fn program() -> Vec<Segment> {
    vec![
        // The study's switching ramp on y, then crawling square waves on y
        // and z, then a constant x field: every transition is a step.
        Segment {
            duration_us: 750_000,
            repeat: 1,
            axes: [
                Waveform::ZERO,
                Waveform::ramp(0.0, 25.0, 0.75),
                Waveform::ZERO,
            ],
        },
        Segment {
            duration_us: 500_000,
            repeat: 3,
            axes: [
                Waveform::ZERO,
                Waveform::square(10.0, 2.0, 0.0),
                Waveform::square(10.0, 2.0, 180.0),
            ],
        },
        Segment {
            duration_us: 200_000,
            repeat: 1,
            axes: [
                Waveform::constant(-20.0),
                Waveform::ZERO,
                Waveform::sine(5.0, 3.0, 90.0),
            ],
        },
    ]
}

fn start(rig: &mut Rig, p: &[Segment]) {
    assert_eq!(
        rig.ask(&H::ProgramBegin {
            id: 1,
            segments: p.len() as u16,
            checksum: program_checksum(p)
        }),
        D::Ack
    );
    for (i, s) in p.iter().enumerate() {
        assert_eq!(
            rig.ask(&H::ProgramSegment {
                index: i as u16,
                segment: *s
            }),
            D::Ack
        );
    }
    assert_eq!(rig.ask(&H::ProgramCommit { id: 1 }), D::Ack);
    assert_eq!(
        rig.ask(&H::Run {
            id: 1,
            start: Start::Now
        }),
        D::Ack
    );
}

fn max_step(c: &Config) -> [f32; 3] {
    core::array::from_fn(|i| c.slew_mt_per_s[i] / c.tick_hz as f32 * 1.0001)
}

/// Runs with heartbeats every 100 ms; checks the slew limit on every tick.
fn run_checked(rig: &mut Rig, ticks: u64) {
    let step = max_step(rig.dev.config());
    let mut prev = rig.last.setpoint_mt;
    for _ in 0..ticks {
        if rig.now % 1_000 == 0 {
            rig.send(&H::Heartbeat);
            rig.drain();
        }
        let out = rig.tick();
        for i in 0..3 {
            assert!(
                (out.setpoint_mt[i] - prev[i]).abs() <= step[i],
                "tick {}: {:?} -> {:?}",
                rig.now,
                prev,
                out.setpoint_mt
            );
        }
        prev = out.setpoint_mt;
    }
}

#[test]
fn a_program_plays_within_the_slew_limit_and_ends_at_zero() {
    let mut rig = Rig::new(Config::default());
    let p = program();
    start(&mut rig, &p);
    run_checked(&mut rig, 100);
    assert_eq!(rig.dev.status().state, State::Running);
    assert_eq!(rig.dev.status().segment, Some(0));
    // 7500 + 15000 + 2000 ticks of program, then the ramp-down.
    run_checked(&mut rig, 24_400);
    assert_eq!(rig.dev.status().segment, Some(2));
    run_checked(&mut rig, 2_000);
    assert_eq!(rig.dev.status().state, State::Idle);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    assert_eq!(rig.last.voltage_v, [0.0; 3]);
    assert_eq!(rig.dev.fault(), None);
}

#[test]
fn the_current_follows_the_field_through_the_loop() {
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [
            Waveform::constant(20.0),
            Waveform::sine(5.0, 2.0, 0.0),
            Waveform::ZERO,
        ],
    });
    let mut worst = 0f32;
    for _ in 0..20_000 {
        let out = rig.fed_tick(1_000);
        for i in 0..3 {
            worst = worst.max((rig.measured[i] - out.current_ref_a[i]).abs());
            assert!(out.voltage_v[i].abs() <= 48.0);
        }
    }
    assert!((rig.measured[0] - 10.0).abs() < 1e-3, "{:?}", rig.measured);
    // Feed-forward keeps the slewed transient within a few tens of mA.
    assert!(worst < 0.1, "{worst}");
    assert_eq!(rig.dev.fault(), None);
}

#[test]
fn stop_ramps_down_under_the_slew_limit() {
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [
            Waveform::constant(30.0),
            Waveform::constant(-25.0),
            Waveform::constant(15.0),
        ],
    });
    run_checked(&mut rig, 700);
    assert_eq!(rig.last.setpoint_mt, [30.0, -25.0, 15.0]);
    assert_eq!(rig.ask(&H::Stop), D::Ack);
    rig.tick();
    assert_eq!(rig.dev.status().state, State::RampingDown);
    // 30 mT at 500 mT/s: 600 ticks of 0.05 mT, one more for what the
    // f32 sums may lose (a unit in the last place of 30 mT a tick), and
    // the bound's one tick more.
    let bound = rig.dev.config().ramp_down_ticks();
    assert_eq!(bound, 602);
    run_checked(&mut rig, bound - 1);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    assert_eq!(rig.dev.status().state, State::Idle);
}

#[test]
fn emergency_stop_during_a_program_zeroes_at_once_and_latches() {
    let mut rig = Rig::new(Config::default());
    start(&mut rig, &program());
    run_checked(&mut rig, 5_000);
    assert!(rig.last.setpoint_mt[1] > 10.0);
    // Queue some replies, then the stop: its Ack overtakes them.
    rig.send(&H::Ping);
    rig.send(&H::GetStatus);
    let seq = rig.send(&H::EmergencyStop);
    let f = rig.drain();
    assert_eq!((f[0].seq, &f[0].message), (seq, &D::Ack));
    assert!(f.iter().any(
        |f| matches!(f.message, D::Fault(r) if r.fault == Fault::EmergencyStop && r.tick == 5_000)
    ));
    assert_eq!(rig.dev.status().setpoint_mt, [0.0; 3]);
    let out = rig.tick();
    assert_eq!(out.setpoint_mt, [0.0; 3]);
    assert_eq!(out.voltage_v, [0.0; 3]);
    let st = rig.dev.status();
    assert_eq!(st.state, State::Faulted);
    assert_eq!(
        st.fault.map(|r| (r.fault, r.tick)),
        Some((Fault::EmergencyStop, 5_000))
    );
    // Latched: nothing that makes a field is accepted until cleared.
    let refused = D::Nack(NackReason::Faulted {
        fault: Fault::EmergencyStop,
    });
    assert_eq!(
        rig.ask(&H::Run {
            id: 1,
            start: Start::Now
        }),
        refused
    );
    assert_eq!(
        rig.ask(&H::SetWaveforms {
            axes: [Waveform::constant(1.0), Waveform::ZERO, Waveform::ZERO]
        }),
        refused
    );
    rig.run(1_000);
    assert_eq!(rig.last.setpoint_mt, [0.0; 3]);
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    assert_eq!(rig.dev.status().state, State::Idle);
    assert_eq!(
        rig.ask(&H::Run {
            id: 1,
            start: Start::Now
        }),
        D::Ack
    );
}

#[test]
fn the_watchdog_ramps_a_program_down_and_latches_link_lost() {
    let cfg = Config::default();
    let mut rig = Rig::new(cfg);
    start(&mut rig, &program());
    let last_frame = rig.now;
    let step = max_step(&cfg);
    let mut prev = [0f32; 3];
    let mut latched_at = None;
    let mut zero_at = None;
    for _ in 0..10_000 {
        let out = rig.tick();
        for i in 0..3 {
            assert!((out.setpoint_mt[i] - prev[i]).abs() <= step[i]);
        }
        prev = out.setpoint_mt;
        if latched_at.is_none() {
            latched_at = rig.dev.fault().map(|r| r.tick);
        }
        if latched_at.is_some() && zero_at.is_none() && out.setpoint_mt == [0.0; 3] {
            zero_at = Some(rig.now - 1);
        }
    }
    let latched_at = latched_at.expect("watchdog never fired");
    // 500 ms = 5000 ticks without a frame; fires on the first tick past it.
    assert_eq!(latched_at, last_frame + 5_001);
    assert_eq!(rig.dev.fault().unwrap().fault, Fault::LinkLost);
    let zero_at = zero_at.unwrap();
    // Bound: the ramp-down never takes longer than limit / slew (60 ms).
    assert!(
        zero_at - latched_at <= cfg.ramp_down_ticks(),
        "{}",
        zero_at - latched_at
    );
    assert_eq!(rig.dev.status().state, State::Faulted);
    let frames = rig.drain();
    assert!(frames
        .iter()
        .any(|f| matches!(f.message, D::Fault(r) if r.fault == Fault::LinkLost)));
}

#[test]
fn heartbeats_keep_the_watchdog_fed_and_idle_needs_no_feeding() {
    let mut rig = Rig::new(Config::default());
    rig.run(20_000);
    assert_eq!(rig.dev.fault(), None);
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(2.0), Waveform::ZERO, Waveform::ZERO],
    });
    for _ in 0..20_000 {
        rig.fed_tick(4_000);
    }
    assert_eq!(rig.dev.fault(), None);
    assert_eq!(rig.dev.status().state, State::Holding);
}

#[test]
fn a_client_that_only_asks_does_not_keep_a_field_on() {
    // A field set by a host that then went, with a monitor polling the
    // status every 10 ms and subscribing, pinging and saying hello, as a
    // monitor and a status loop do: none of it feeds the watchdog, which
    // latches LinkLost 500 ms (5000 ticks) after the command.
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(2.0), Waveform::ZERO, Waveform::ZERO],
    });
    let last_command = rig.now;
    let asks = [
        H::GetStatus,
        H::Ping,
        H::Subscribe { rate_hz: 10 },
        H::Hello {
            version: PROTOCOL_VERSION,
        },
    ];
    let mut latched = None;
    for k in 0..8_000u64 {
        if k % 100 == 0 {
            rig.send(&asks[(k / 100) as usize % asks.len()]);
        }
        rig.tick();
        if latched.is_none() {
            latched = rig.dev.fault();
        }
    }
    let record = latched.expect("the polls kept the field on");
    assert_eq!(record.fault, Fault::LinkLost);
    assert_eq!(record.tick, last_command + 5_001);
    // A refused command is a host that commands: it feeds the watchdog.
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(2.0), Waveform::ZERO, Waveform::ZERO],
    });
    for _ in 0..20_000 {
        if rig.now % 4_000 == 0 {
            rig.send(&H::Run {
                id: 99,
                start: Start::Now,
            });
        }
        rig.tick();
    }
    assert_eq!(rig.dev.fault(), None);
}

#[test]
fn overcurrent_latches_and_zeroes_the_output() {
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO, Waveform::constant(10.0), Waveform::ZERO],
    });
    rig.run(1_000);
    // A short in the y driver: the measured current jumps past 15 A.
    let out = rig.dev.tick(rig.now, [0.0, 16.0, 0.0]);
    assert_eq!(out.voltage_v, [0.0; 3]);
    assert_eq!(out.setpoint_mt, [0.0; 3]);
    let st = rig.dev.status();
    assert_eq!(st.state, State::Faulted);
    assert_eq!(
        st.fault.map(|r| (r.fault, r.tick)),
        Some((Fault::Overcurrent { axis: Axis::Y }, 1_000))
    );
}

#[test]
fn an_open_coil_is_a_tracking_error() {
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO, Waveform::ZERO, Waveform::constant(10.0)],
    });
    // The z coil is open: no current flows whatever the voltage.
    let mut fault = None;
    for n in 0..2_000u64 {
        let out = rig.dev.tick(n, [0.0; 3]);
        if let Some(r) = rig.dev.fault() {
            fault = Some(r);
            assert_eq!(out.voltage_v, [0.0; 3]);
            break;
        }
    }
    let r = fault.expect("no fault");
    assert_eq!(r.fault, Fault::TrackingError { axis: Axis::Z });
    // The setpoint passes 1 A (2 mT) on tick 40; 50 ms later it trips.
    assert!((540..=545).contains(&r.tick), "{}", r.tick);
}

#[test]
fn over_temperature_latches_from_the_i2r_estimate() {
    let hot = CoilParams {
        thermal_tau_s: 2.0,
        temp_rise_limit_k: 20.0,
        ..CoilParams::reference_for(30.0)
    };
    let mut cfg = Config::default();
    cfg.coils[0] = hot;
    let mut rig = Rig::new(cfg);
    let r = hold_x_until_a_fault(&mut rig, 30.0, 20_000).expect("no fault");
    assert_eq!(r.fault, Fault::OverTemperature { axis: Axis::X });
    // 15 A in 2.4 ohm at 0.25 K/W settles at 135 K; 20 K is reached after
    // -2 s ln(1 - 20/135) = 0.3207 s at full current. The 60 ms ramp up
    // heats as I^2 grows with t^2, a third as much: 40 ms of full heating,
    // so the trip is expected 3207 + 600 - 200 = 3607 ticks in.
    assert!((3_590..=3_625).contains(&r.tick), "{}", r.tick);
    assert!(rig.dev.status().temperature_rise_k[0] > 20.0);
    assert_eq!(rig.tick().voltage_v, [0.0; 3]);
}

#[test]
fn over_temperature_latches_on_the_reference_coil_just_above_its_limit() {
    // The default rig's x coil (2 mT/A, 2.4 ohm, 0.25 K/W, 600 s, 60 K) at
    // 21.6 mT: 10.8 A, a steady rise of 69.98 K. The first-order model
    // passes 60 K after -600 s ln(1 - 60/69.98) = 1168.6 s of full current
    // (the 43 ms slew up heats a third as much: 29 ms lost). The estimate
    // once stalled 11 K short of such a rise and never tripped.
    let mut rig = Rig::new(Config::default());
    let r = hold_x_until_a_fault(&mut rig, 21.6, 13_000_000).expect("no fault within 1300 s");
    assert_eq!(r.fault, Fault::OverTemperature { axis: Axis::X });
    let t_s = r.tick as f64 * 1e-4;
    assert!((t_s - 1168.6).abs() < 1.0, "tripped at {t_s} s");
}

/// Holds `mt` on x with heartbeats every 1000 ticks for at most `ticks`
/// ticks, and returns the fault that ended it, if one did.
fn hold_x_until_a_fault(rig: &mut Rig, mt: f32, ticks: u64) -> Option<FaultRecord> {
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(mt), Waveform::ZERO, Waveform::ZERO],
    });
    for _ in 0..ticks {
        rig.fed_tick(1_000);
        if let Some(r) = rig.dev.fault() {
            return Some(r);
        }
    }
    None
}

#[test]
fn a_full_scale_square_keeps_the_coil_field_within_the_limit() {
    // The coil as the device models it: the field the current makes stays
    // within 30 mT at every plateau of a full-scale square, at the boards'
    // 10 kHz and at 1 kHz (where one tick's slew step is 0.5 mT). It once
    // went one step past it: 30.05 and 30.50 mT.
    for tick_hz in [10_000u32, 1_000] {
        let square = Waveform::square(30.0, 0.5, 0.0);
        let (rig, peak) = hold_for_4_s(tick_hz, [square, Waveform::ZERO, Waveform::ZERO]);
        assert!(rig.dev.fault().is_none());
        assert!(
            peak > 29.99,
            "{tick_hz} Hz: the square reached only {peak} mT"
        );
        assert!(peak <= 30.0 * (1.0 + 1e-4), "{tick_hz} Hz: {peak} mT");
    }
}

#[test]
fn the_currents_lag_of_a_tick_is_not_counted_off_track() {
    // Full-scale squares on every axis at slower ticks, where one tick's
    // slew step is large: 1.25 A on x at 200 Hz, above the 1 A tracking
    // threshold. The current follows its setpoint a tick later; compared
    // with the setpoint of its own tick, every edge's ramp (12 ticks, past
    // the 50 ms persistence) latched `TrackingError` at 200 Hz.
    for tick_hz in [200u32, 1_000, 10_000] {
        let axes = [30.0, 25.0, 15.0].map(|mt| Waveform::square(mt, 0.5, 0.0));
        let (rig, _) = hold_for_4_s(tick_hz, axes);
        assert_eq!(rig.dev.fault(), None, "{tick_hz} Hz");
        assert_eq!(rig.dev.state(), State::Holding, "{tick_hz} Hz");
    }
}

/// Holds `axes` for 4 s at `tick_hz` with heartbeats every 100 ms, on the
/// coils as the device models them; returns the rig and the largest field
/// (mT) the x coil's current made.
fn hold_for_4_s(tick_hz: u32, axes: [Waveform; 3]) -> (Rig, f32) {
    let mut rig = Rig::new(Config {
        tick_hz,
        ..Config::default()
    });
    rig.ask(&H::SetWaveforms { axes });
    let mut peak = 0f32;
    for _ in 0..4 * tick_hz {
        rig.fed_tick(u64::from(tick_hz / 10));
        peak = peak.max(rig.measured[0].abs() * 2.0);
    }
    (rig, peak)
}

#[test]
fn the_drivers_go_off_once_the_coil_is_at_zero() {
    // A stop from a full-scale hold, and a link loss from one: the current
    // follows the setpoint a tick later, so the tick whose setpoint reaches
    // zero is still driven, and the coil is at zero when the drivers go
    // off. Going off on that tick would leave the coil to decay from the
    // ramp's last step (up to 0.025 A here; 0.0044 A from 10.01 mT). The
    // fields are chosen for last steps of different sizes.
    for (stop, b) in [true, false]
        .into_iter()
        .flat_map(|s| [(s, 30.0), (s, 10.01), (s, 29.98)])
    {
        let mut rig = Rig::new(Config::default());
        rig.ask(&H::SetWaveforms {
            axes: [Waveform::constant(b), Waveform::ZERO, Waveform::ZERO],
        });
        rig.run(1_000);
        if stop {
            rig.ask(&H::Stop);
        }
        let settled = if stop { State::Idle } else { State::Faulted };
        for ticks in 0.. {
            assert!(ticks < 7_000, "stop {stop}: no end");
            let out = rig.tick();
            if rig.dev.state() == settled {
                assert!(!out.drivers_enabled, "stop {stop}: {out:?}");
                break;
            }
            assert!(out.drivers_enabled, "stop {stop}: the ramp is driven");
        }
        // What is left is the feed-forward's error on a step (it takes the
        // coil's rise as straight over the tick), some 2 % of a step.
        let i = rig.measured[0];
        assert!(
            i.abs() < 1e-3,
            "stop {stop}, {b} mT: {i} A left in the coil"
        );
    }
}

#[test]
fn preview_matches_the_device_tick_for_tick() {
    let cfg = Config::default();
    let p = program();
    preview_matches_the_device(cfg, &p);
    // Refused programs are refused by the preview too, with the index.
    let mut bad = p.clone();
    bad[1].axes[2] = Waveform::constant(16.0);
    assert!(matches!(
        Preview::new(cfg, &bad).err(),
        Some((1, NackReason::LimitExceeded { axis: Axis::Z, .. }))
    ));
}

#[test]
fn preview_matches_the_device_on_coils_whose_constant_is_no_power_of_two() {
    // A current reference is the field times the reciprocal the device
    // takes once, which differs from the field over the constant in the
    // last place for most fields.
    let mut cfg = Config::default();
    for c in &mut cfg.coils {
        c.mt_per_a = 2.3;
    }
    preview_matches_the_device(cfg, &program());
}

/// Plays `p` on a device and in the preview, and checks that every tick's
/// setpoints agree exactly.
fn preview_matches_the_device(cfg: Config, p: &[Segment]) {
    let preview: Vec<_> = Preview::new(cfg, p).unwrap().collect();
    let mut rig = Rig::new(cfg);
    start(&mut rig, p);
    for s in &preview {
        let out = rig.fed_tick(1_000);
        assert_eq!(out.setpoint_mt, s.setpoint_mt, "tick {}", s.tick);
        assert_eq!(out.current_ref_a, s.current_ref_a, "tick {}", s.tick);
    }
    assert_eq!(preview.last().unwrap().setpoint_mt, [0.0; 3]);
    // The preview ends on the tick whose setpoint is zero; the device drives
    // the coil to it on that tick and is idle on the next.
    assert_eq!(rig.dev.status().state, State::RampingDown);
    let out = rig.tick();
    assert_eq!(rig.dev.status().state, State::Idle);
    assert!(
        !out.drivers_enabled && out.setpoint_mt == [0.0; 3],
        "{out:?}"
    );
}

#[test]
fn without_current_sensing_the_loop_runs_on_the_coil_model() {
    let cfg = Config {
        current_sense: false,
        ..Config::default()
    };
    let mut rig = Rig::new(cfg);
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    });
    // Whatever the inputs say is ignored: no reading is believed.
    let mut out = rig.dev.tick(rig.now, [f32::NAN, 100.0, -100.0]);
    for n in 1..1_000 {
        out = rig.dev.tick(rig.now + n, [f32::NAN, 100.0, -100.0]);
    }
    assert_eq!(rig.dev.fault(), None);
    assert!(out.drivers_enabled);
    assert_eq!(out.setpoint_mt, [10.0, 0.0, 0.0]);
    assert_eq!(out.current_ref_a, [5.0, 0.0, 0.0]);
    // Feed-forward alone: R I on a held field.
    assert!((out.voltage_v[0] - 2.4 * 5.0).abs() < 1e-4, "{out:?}");
    assert_eq!(&out.voltage_v[1..], &[0.0, 0.0]);
    // The current reported is the reference, and it heats the model.
    let st = rig.dev.status();
    assert_eq!(st.current_a, [5.0, 0.0, 0.0]);
    assert!(st.temperature_rise_k[0] > 0.0 && st.temperature_rise_k[1] == 0.0);
    // On the way up the model's L dI/dt is in the voltage too.
    let mut rig = Rig::new(cfg);
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO, Waveform::constant(-10.0), Waveform::ZERO],
    });
    let out = rig.tick();
    let di = -500.0 / 10_000.0 / 2.0;
    let expect = 2.4 * di + 0.033 * 10_000.0 * di;
    assert!((out.voltage_v[1] - expect).abs() < 1e-3, "{out:?}");
}

#[test]
fn a_restart_after_a_fault_starts_from_a_fresh_loop() {
    // A reading stuck at 14 A while 5 A is asked: the integrator winds
    // toward -48 V until the tracking check latches.
    let mut rig = Rig::new(Config::default());
    let hold = H::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    };
    assert_eq!(rig.ask(&hold), D::Ack);
    let mut n = 0;
    while rig.dev.fault().is_none() {
        rig.dev.tick(rig.now, [14.0, 0.0, 0.0]);
        rig.now += 1;
        n += 1;
        assert!(n < 5_000, "no tracking fault");
    }
    assert_eq!(
        rig.dev.fault().map(|r| r.fault),
        Some(Fault::TrackingError { axis: Axis::X })
    );
    rig.run(10);
    assert_eq!(rig.ask(&H::ClearFault), D::Ack);
    // The same hold on a healthy coil, from rest: the voltages are those of
    // a device that never faulted, tick for tick.
    rig.measured = [0.0; 3];
    rig.plants.iter_mut().for_each(|p| p.i = 0.0);
    assert_eq!(rig.ask(&hold), D::Ack);
    let mut fresh = Rig::new(Config::default());
    assert_eq!(fresh.ask(&hold), D::Ack);
    for n in 0..50 {
        let (a, b) = (rig.tick(), fresh.tick());
        assert_eq!(a.voltage_v, b.voltage_v, "tick {n}");
    }
}

#[test]
fn zero_waveforms_are_watched_like_any_other_and_so_is_the_ramp_to_them() {
    // Holding zero on every axis, at zero: the drivers are on, so a silent
    // link latches LinkLost (ramping from zero ends at once) and the
    // device ends faulted with the drivers off.
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO; 3],
    });
    rig.run(4_990);
    assert_eq!(rig.dev.fault(), None, "before the 5000-tick timeout");
    assert_eq!(rig.dev.status().state, State::Holding);
    assert!(rig.last.drivers_enabled);
    rig.run(20);
    let record = rig.dev.fault().expect("LinkLost latched");
    assert_eq!(record.fault, Fault::LinkLost);
    assert!(
        (5_000..=5_002).contains(&record.tick),
        "latched at tick {}",
        record.tick
    );
    rig.run(2);
    assert_eq!(rig.dev.status().state, State::Faulted);
    assert!(!rig.last.drivers_enabled);
    // Stop instead turns the drivers off, and an idle device is not
    // watched.
    let mut rig = Rig::new(Config::default());
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO; 3],
    });
    rig.run(10);
    rig.ask(&H::Stop);
    rig.run(20_000);
    assert_eq!(rig.dev.fault(), None);
    assert_eq!(rig.dev.status().state, State::Idle);
    assert!(!rig.last.drivers_enabled);
    // A slow slew (10 mT/s): switching 10 mT to zero takes a second, past
    // the 500 ms watchdog, and the link falls silent as it starts. The
    // ramp is guarded until the setpoint is zero.
    let mut rig = Rig::new(Config {
        slew_mt_per_s: [10.0; 3],
        ..Config::default()
    });
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
    });
    for _ in 0..11_000 {
        if rig.now % 1_000 == 0 {
            rig.send(&H::Heartbeat);
            rig.drain();
        }
        rig.tick();
    }
    assert_eq!(rig.last.setpoint_mt[0], 10.0);
    rig.ask(&H::SetWaveforms {
        axes: [Waveform::ZERO; 3],
    });
    rig.run(6_000);
    assert_eq!(rig.dev.fault().map(|r| r.fault), Some(Fault::LinkLost));
}

#[test]
fn an_idle_device_does_not_track_an_offset_reading() {
    // Idle, the loop does not drive: a sensor offset of 2 A (below the
    // trip) is no tracking error however long it lasts.
    let mut rig = Rig::new(Config::default());
    for n in 0..2_000 {
        rig.dev.tick(n, [2.0, -2.0, 2.0]);
    }
    assert_eq!(rig.dev.fault(), None);
}

#[test]
fn a_program_stopped_any_way_reports_no_segment() {
    for stop in [
        H::Stop,
        H::EmergencyStop,
        H::SetWaveforms {
            axes: [Waveform::ZERO; 3],
        },
    ] {
        let mut rig = Rig::new(Config::default());
        start(&mut rig, &program());
        run_checked(&mut rig, 100);
        assert_eq!(rig.dev.status().segment, Some(0));
        rig.ask(&stop);
        rig.tick();
        assert_eq!(rig.dev.status().segment, None, "after {stop:?}");
        assert_ne!(rig.dev.status().state, State::Running, "after {stop:?}");
    }
}
