//! The firmware path alone: a program uploaded to the firmware core and run
//! against the R-L coil plant at the control tick, with the coil currents
//! recorded at every tick.
//!
//! The loop is [`crate::sim::Simulator`]'s, tick for tick (the same upload
//! frames, the same heartbeats, the world left out), so that a world
//! replayed under these currents at the control tick sees exactly the field
//! the simulator would have given it.

use std::time::Instant;

use helmsman_firmware::Device;
use helmsman_protocol::frame::{self, Decoder};
use helmsman_protocol::segment::program_checksum;
use helmsman_protocol::{
    DeviceMessage, HostMessage, NackReason, Segment, Start, State, MAX_FRAME_LEN,
};

use crate::coil::{AxisPlant, Rig};
use crate::sim::{device_config, CAPACITY, HEARTBEAT_PERIOD_S, IDENTITY};

/// Coil currents per control tick of one run of a program.
#[derive(Debug, Clone)]
pub struct CoilLog {
    /// Control ticks per second.
    pub tick_hz: u32,
    /// Currents (A) per axis after each tick, index = tick.
    pub currents: Vec<[f64; 3]>,
    /// Ticks spent uploading and starting the program (zero field).
    pub upload_ticks: u64,
    /// Wall-clock seconds the firmware core and the plant took.
    pub wall_s: f64,
    /// Whether the device faulted.
    pub faulted: bool,
}

impl CoilLog {
    /// Simulated time covered (s).
    pub fn duration_s(&self) -> f64 {
        self.currents.len() as f64 / f64::from(self.tick_hz)
    }

    /// Control tick (s).
    pub fn tick_s(&self) -> f64 {
        1.0 / f64::from(self.tick_hz)
    }
}

/// Why a program could not be recorded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The device refused a request.
    #[error("the device refused {request}: {reason:?}")]
    Refused {
        /// The request.
        request: &'static str,
        /// The device's reason.
        reason: NackReason,
    },
    /// The device did not answer.
    #[error("the device gave no reply to {0}")]
    NoReply(&'static str),
    /// The program did not end within the tick budget.
    #[error("the program did not end within {0} ticks")]
    DidNotEnd(u64),
}

struct Rigged {
    device: Device<CAPACITY>,
    plants: [AxisPlant; 3],
    tick: u64,
    dt_s: f64,
    heartbeat_seq: u16,
    currents: Vec<[f64; 3]>,
}

impl Rigged {
    fn step(&mut self) {
        let measured = self.plants.each_ref().map(|p| p.current() as f32);
        let out = self.device.tick(self.tick, measured);
        for (plant, v) in self.plants.iter_mut().zip(out.voltage_v) {
            plant.step(f64::from(v), self.dt_s);
        }
        self.currents
            .push(self.plants.each_ref().map(AxisPlant::current));
        self.tick += 1;
    }

    /// As `Simulator::drive(1)`: a heartbeat when due, one tick, replies dropped.
    fn drive_one(&mut self, every: u64, wire: &mut [u8; MAX_FRAME_LEN]) {
        if self.tick % every == 0 {
            self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
            if let Ok(n) = frame::encode(self.heartbeat_seq, &HostMessage::Heartbeat, wire) {
                self.device.receive(self.tick, &wire[..n]);
            }
        }
        self.step();
        while self.device.pop_tx(wire).is_some() {}
    }

    /// As `Simulator::request`: send, then up to ten ticks for the reply.
    fn request(
        &mut self,
        seq: u16,
        name: &'static str,
        message: &HostMessage,
    ) -> Result<(), RecordError> {
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, message, &mut wire).map_err(|_| RecordError::NoReply(name))?;
        self.device.receive(self.tick, &wire[..n]);
        let mut decoder = Decoder::new();
        for _ in 0..10 {
            while let Some(n) = self.device.pop_tx(&mut wire) {
                for &b in &wire[..n] {
                    if let Some(Ok(f)) = decoder.push::<DeviceMessage>(b) {
                        match f.message {
                            DeviceMessage::Ack if f.seq == seq => return Ok(()),
                            DeviceMessage::Nack(reason) if f.seq == seq => {
                                return Err(RecordError::Refused {
                                    request: name,
                                    reason,
                                })
                            }
                            _ => {}
                        }
                    }
                }
            }
            self.step();
        }
        Err(RecordError::NoReply(name))
    }
}

/// Uploads `segments` to a fresh device on the default rig, runs them until
/// the device is idle again (at most `max_ticks`), then `settle_ticks` more,
/// recording the coil currents at every tick.
pub fn record(
    segments: &[Segment],
    max_ticks: u64,
    settle_ticks: u64,
) -> Result<CoilLog, RecordError> {
    let rig = Rig::default();
    let config = device_config(&rig);
    let tick_hz = config.tick_hz;
    let started = Instant::now();
    let mut r = Rigged {
        device: Device::new(config, IDENTITY),
        plants: rig.plants(),
        tick: 0,
        dt_s: 1.0 / f64::from(tick_hz),
        heartbeat_seq: 0x8000,
        currents: Vec::with_capacity((max_ticks + settle_ticks) as usize),
    };
    const ID: u32 = 1;
    let count = u16::try_from(segments.len()).unwrap_or(u16::MAX);
    let mut seq = 0u16;
    let mut next = || {
        seq = seq.wrapping_add(1);
        seq
    };
    r.request(
        next(),
        "ProgramBegin",
        &HostMessage::ProgramBegin {
            id: ID,
            segments: count,
            checksum: program_checksum(segments),
        },
    )?;
    for (index, segment) in segments.iter().enumerate() {
        let index = u16::try_from(index).unwrap_or(u16::MAX);
        r.request(
            next(),
            "ProgramSegment",
            &HostMessage::ProgramSegment {
                index,
                segment: *segment,
            },
        )?;
    }
    r.request(
        next(),
        "ProgramCommit",
        &HostMessage::ProgramCommit { id: ID },
    )?;
    r.request(
        next(),
        "Run",
        &HostMessage::Run {
            id: ID,
            start: Start::Now,
        },
    )?;
    let upload_ticks = r.tick;
    let every = ((HEARTBEAT_PERIOD_S * f64::from(tick_hz)) as u64).max(1);
    let mut wire = [0u8; MAX_FRAME_LEN];
    let mut settled = false;
    for _ in 0..max_ticks {
        r.drive_one(every, &mut wire);
        if matches!(r.device.state(), State::Idle | State::Faulted) {
            settled = true;
            break;
        }
    }
    if !settled {
        return Err(RecordError::DidNotEnd(max_ticks));
    }
    for _ in 0..settle_ticks {
        r.drive_one(every, &mut wire);
    }
    Ok(CoilLog {
        tick_hz,
        upload_ticks,
        wall_s: started.elapsed().as_secs_f64(),
        faulted: r.device.fault().is_some(),
        currents: r.currents,
    })
}
