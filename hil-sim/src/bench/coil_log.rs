//! The firmware path alone: a program uploaded to the firmware core and run
//! against the R-L coil plant at the control tick, with the coil currents
//! recorded at every tick.
//!
//! It is [`crate::sim::Simulator`] itself, on the scene without a robot
//! (the same upload frames, the same heartbeats, the same tick loop), with
//! its per-tick current log switched on, so that a world replayed under
//! these currents at the control tick sees exactly the field the simulator
//! would have given it.

use super::clock::Stopwatch;

use helmsman_protocol::Segment;

use crate::coil::between::TickCurrents;
use crate::scene::SceneError;
use crate::sim::{Simulator, StartError};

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
    /// CPU time of the recording thread (s).
    pub cpu_s: f64,
    /// Whether the device faulted.
    pub faulted: bool,
    /// CPU time (s) of the firmware core alone over the same ticks, fed
    /// the recorded currents as its measurements
    /// ([`Simulator::tick_device_alone`]).
    pub device_cpu_s: f64,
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

    /// The recorded currents between ticks, as the simulator's world sees
    /// them (from zero at power-on).
    pub fn between(&self) -> TickCurrents<'_> {
        TickCurrents {
            tick_s: self.tick_s(),
            first: 0,
            before: [0.0; 3],
            after: &self.currents,
        }
    }
}

/// Why a program could not be recorded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The device did not take the program (refused or did not answer).
    #[error(transparent)]
    Start(#[from] StartError),
    /// The rig without a robot could not be built.
    #[error("the coil-only scene: {0}")]
    Scene(String),
    /// The program did not end within the tick budget.
    #[error("the program did not end within {0} ticks")]
    DidNotEnd(u64),
}

impl From<SceneError> for RecordError {
    fn from(e: SceneError) -> Self {
        RecordError::Scene(e.to_string())
    }
}

/// Uploads `segments` to a fresh simulated rig without a robot, runs them
/// until the device is idle again (at most `max_ticks`), then
/// `settle_ticks` more, recording the coil currents at every tick.
pub fn record(
    segments: &[Segment],
    max_ticks: u64,
    settle_ticks: u64,
) -> Result<CoilLog, RecordError> {
    let scene = crate::scenes::load("coil-only").map_err(|e| RecordError::Scene(e.to_string()))?;
    let started = Stopwatch::start();
    let mut sim = Simulator::new(&scene)?;
    sim.log_currents_for((max_ticks + settle_ticks).min(1 << 24) as usize);
    sim.start_program(segments)?;
    let upload_ticks = sim.tick();
    if !sim.run_until_idle(max_ticks) {
        return Err(RecordError::DidNotEnd(max_ticks));
    }
    sim.drive(settle_ticks);
    let took = started.elapsed();
    let currents = sim.take_current_log();
    // The device alone over the same program, measuring what the plants
    // carried: what the firmware path costs without the plants and the log.
    let mut alone = Simulator::new(&scene)?;
    alone.start_program(segments)?;
    let from = (alone.tick() as usize).min(currents.len());
    let device = Stopwatch::start();
    alone.tick_device_alone(&currents[from..]);
    let device_cpu_s =
        device.elapsed().cpu_s * currents.len() as f64 / (currents.len() - from).max(1) as f64;
    Ok(CoilLog {
        tick_hz: sim.tick_hz(),
        upload_ticks,
        wall_s: took.wall_s,
        cpu_s: took.cpu_s,
        faulted: sim.device().fault().is_some(),
        currents,
        device_cpu_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::Waveform;

    #[test]
    fn every_tick_is_logged_and_the_field_follows_the_program() {
        let segments = [Segment {
            duration_us: 50_000,
            repeat: 1,
            axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
        }];
        let log = record(&segments, 10_000, 100).unwrap();
        assert!(!log.faulted);
        // Upload ticks, the program, the ramp down and the settling ticks.
        assert!(log.currents.len() as u64 > log.upload_ticks + 500 + 100);
        // Nothing flows during the upload; x carries current during the
        // program, y and z none; the run ends near zero.
        assert!(log.currents[..log.upload_ticks as usize]
            .iter()
            .all(|c| *c == [0.0; 3]));
        let mid = log.currents[log.upload_ticks as usize + 400];
        assert!(mid[0] > 0.1, "{mid:?}");
        assert_eq!((mid[1], mid[2]), (0.0, 0.0));
        assert!(log.currents.last().unwrap()[0].abs() < 1e-3 * mid[0]);
    }
}
