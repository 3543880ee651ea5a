//! A test host for the device core: frames out, replies in, and an R-L
//! plant per axis so the current loop has something to drive.

#![allow(dead_code)]

use helmsman_firmware::{Config, Device, Identity, Output};
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::{DeviceMessage, Frame, HostMessage, MAX_FRAME_LEN};

/// The identity every test device reports.
pub const IDENTITY: Identity = Identity {
    firmware: "helmsman-test",
    version: "0.1.0",
    capabilities: 0,
};

/// The exact discrete R-L plant of one axis.
#[derive(Clone, Copy)]
pub struct Plant {
    /// Resistance, ohm.
    pub r: f64,
    /// Inductance, H.
    pub l: f64,
    /// Current, A.
    pub i: f64,
    /// Tick period, s.
    pub dt: f64,
}

impl Plant {
    /// Holds `v` volt for one tick; returns the current after it.
    pub fn step(&mut self, v: f32) -> f32 {
        let a = (-self.dt * self.r / self.l).exp();
        self.i = self.i * a + v as f64 / self.r * (1.0 - a);
        self.i as f32
    }
}

/// A device, its host side and its coils.
pub struct Rig {
    /// The device under test.
    pub dev: Device<64>,
    /// The tick the next `tick` runs.
    pub now: u64,
    /// The last sequence number sent.
    pub seq: u16,
    /// The coils.
    pub plants: [Plant; 3],
    /// The coil currents the next tick measures.
    pub measured: [f32; 3],
    /// The last tick's output.
    pub last: Output,
    decoder: Decoder,
}

impl Rig {
    /// A rig with the coils of `config`.
    pub fn new(config: Config) -> Rig {
        let dt = 1.0 / config.tick_hz as f64;
        let plants = core::array::from_fn(|i| Plant {
            r: config.coils[i].r_ohm as f64,
            l: config.coils[i].l_h as f64,
            i: 0.0,
            dt,
        });
        Rig {
            dev: Device::new(config, IDENTITY),
            now: 0,
            seq: 0,
            plants,
            measured: [0.0; 3],
            last: Output::default(),
            decoder: Decoder::new(),
        }
    }

    /// Sends a message with the next sequence number; returns that number.
    pub fn send(&mut self, m: &HostMessage) -> u16 {
        self.seq = self.seq.wrapping_add(1);
        self.send_seq(self.seq, m);
        self.seq
    }

    /// Sends a message with sequence number `seq`.
    pub fn send_seq(&mut self, seq: u16, m: &HostMessage) {
        let mut buf = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, m, &mut buf).unwrap();
        self.dev.receive(self.now, &buf[..n]);
    }

    /// Every frame the device has queued.
    pub fn drain(&mut self) -> Vec<Frame<DeviceMessage>> {
        let mut out = Vec::new();
        let mut buf = [0u8; MAX_FRAME_LEN];
        while let Some(n) = self.dev.pop_tx(&mut buf) {
            for &b in &buf[..n] {
                if let Some(r) = self.decoder.push::<DeviceMessage>(b) {
                    out.push(r.expect("device sent a bad frame"));
                }
            }
        }
        out
    }

    /// Sends and returns the reply to it (other frames are discarded).
    pub fn ask(&mut self, m: &HostMessage) -> DeviceMessage {
        let seq = self.send(m);
        let frames = self.drain();
        frames
            .into_iter()
            .find(|f| {
                f.seq == seq
                    && !matches!(
                        f.message,
                        DeviceMessage::Telemetry(_) | DeviceMessage::Fault(_)
                    )
            })
            .map(|f| f.message)
            .expect("no reply")
    }

    /// One tick with the plant closing the loop.
    pub fn tick(&mut self) -> Output {
        let out = self.dev.tick(self.now, self.measured);
        for i in 0..3 {
            self.measured[i] = self.plants[i].step(out.voltage_v[i]);
        }
        self.now += 1;
        self.last = out;
        out
    }

    /// One tick, a host `Heartbeat` sent first on every tick that is a
    /// multiple of `every` (the watchdog fed as a host that holds a field).
    pub fn fed_tick(&mut self, every: u64) -> Output {
        if self.now % every == 0 {
            self.send(&HostMessage::Heartbeat);
        }
        self.tick()
    }

    /// Runs `ticks` ticks.
    pub fn run(&mut self, ticks: u64) {
        for _ in 0..ticks {
            self.tick();
        }
    }
}

/// Proptest's configuration with `cases` cases, or `PROPTEST_CASES` when
/// set (for longer runs).
pub fn proptest_config(cases: u32) -> proptest::prelude::ProptestConfig {
    proptest::prelude::ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(cases),
        ..proptest::prelude::ProptestConfig::default()
    }
}

/// Any f32, with the awkward ones often.
pub fn any_f32() -> impl proptest::strategy::Strategy<Value = f32> {
    use proptest::prelude::*;
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(0.0),
        -40.0f32..40.0,
        0.001f32..1000.0,
    ]
}

/// Waveforms with any values at all in every field.
pub fn any_waveform() -> impl proptest::strategy::Strategy<Value = helmsman_protocol::Waveform> {
    use helmsman_protocol::{Shape, Waveform};
    use proptest::prelude::*;
    let shape = prop_oneof![
        Just(Shape::Constant),
        any_f32().prop_map(|duty| Shape::Square { duty }),
        Just(Shape::Sine),
        Just(Shape::Ramp),
    ];
    (shape, any_f32(), any_f32(), any_f32(), any_f32()).prop_map(|(shape, a, o, fr, p)| Waveform {
        shape,
        amplitude_mt: a,
        offset_mt: o,
        frequency_hz: fr,
        phase_deg: p,
    })
}
