//! A gait program under ideal field steps: the reference the full path is
//! measured against.
//!
//! The full path ([`crate::sim::Simulator`]) plays a program through the
//! device core (limiter and slew, current loop) and the R-L coils, so every
//! edge of a square wave reaches the robot as a ramp. Here the same segments
//! are evaluated by the device's own waveform generators, tick for tick as
//! its sequencer plays them (each play restarting the waveforms at zero),
//! and the field is applied to the scene's world at once, uniform over the
//! workspace: no slew limit, no coil lag, no field map. Comparing the two
//! runs of one script shows what the rig does to a demonstration.

use helmsman_firmware::sequencer::segment_ticks;
use helmsman_firmware::waveform;
use helmsman_protocol::Segment;

use crate::robot::world::{Sample, StepError, World};
use crate::scene::{Scene, SceneError};

/// Seconds between recorded samples, as the simulator records them.
const SAMPLE_PERIOD_S: f64 = 0.01;

/// Why an ideal-step run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdealError {
    /// The scene could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The world refused a step.
    #[error("at {t_s:.4} s: {source}")]
    Step {
        /// Simulated time of the step (s).
        t_s: f64,
        /// The world's error.
        source: StepError,
    },
}

/// Runs `segments` on `scene`'s world under ideal field steps at the scene's
/// control tick, then `settle_s` seconds at zero field, and returns a sample
/// every 10 ms (the first at 10 ms, as the simulator's).
pub fn run(scene: &Scene, segments: &[Segment], settle_s: f64) -> Result<Vec<Sample>, IdealError> {
    let mut world = World::from_scene(scene)?;
    let tick_hz = scene.tick_hz;
    let dt = 1.0 / f64::from(tick_hz);
    let sample_every = ((SAMPLE_PERIOD_S / dt).round() as u64).max(1);
    let mut samples = Vec::new();
    let mut tick = 0u64;
    let mut step = |world: &mut World, b_mt: [f32; 3]| -> Result<(), IdealError> {
        let b = b_mt.map(|v| f64::from(v) * 1e-3);
        world.step(dt, &|_| b).map_err(|source| IdealError::Step {
            t_s: tick as f64 * dt,
            source,
        })?;
        tick += 1;
        if tick % sample_every == 0 {
            samples.push(world.sample());
        }
        Ok(())
    };
    for segment in segments {
        let gens = waveform::generators(&segment.axes, tick_hz);
        let ticks = segment_ticks(segment, tick_hz);
        for _ in 0..segment.repeat {
            for n in 0..ticks {
                step(&mut world, waveform::values(&gens, n))?;
            }
        }
    }
    let settle = (settle_s.max(0.0) / dt).round() as u64;
    for _ in 0..settle {
        step(&mut world, [0.0; 3])?;
    }
    Ok(samples)
}
