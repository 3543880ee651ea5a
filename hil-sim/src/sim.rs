//! The simulated rig: the firmware core (the same crate a board runs), the
//! R-L coil plant of each axis and, when the scene has one, the robot world,
//! advanced together one control tick at a time.
//!
//! Time is the device's tick count; nothing here reads a clock, so the same
//! inputs give the same outputs whether the rig runs in real time behind a
//! pseudo-terminal or as fast as it can in a test.

use helmsman_firmware::{CoilParams, Config, Device, Identity};
use helmsman_protocol::{Info, State, MAX_FRAME_LEN};

use crate::coil::between::{FieldOfCurrents, TickCurrents};
use crate::coil::{self, AxisPlant};
use crate::robot::world::adaptive::Stepper;
use crate::robot::world::{Sample, World};
use crate::scene::{self, Scene};

/// Program capacity of the simulated device, in segments.
pub const CAPACITY: usize = 1024;

/// Simulated time between two recorded samples, s.
pub const SAMPLE_PERIOD_S: f64 = 0.01;

/// Heartbeat period of [`Simulator::drive`], s (well inside the device's
/// 500 ms watchdog).
pub const HEARTBEAT_PERIOD_S: f64 = 0.1;

/// What the simulated device calls itself in `Info`.
pub const IDENTITY: Identity = Identity {
    firmware: "helmsman-sim",
    version: env!("CARGO_PKG_VERSION"),
    capabilities: Info::CAP_SIMULATED
        | Info::CAP_CURRENT_SENSE
        | Info::CAP_TELEMETRY
        | Info::CAP_START_AT_TICK,
};

/// One recorded instant of the rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Device tick.
    pub tick: u64,
    /// Field setpoint per axis after limits and slew, mT.
    pub setpoint_mt: [f32; 3],
    /// Coil current per axis, A.
    pub current_a: [f64; 3],
    /// Field at the workspace centre from those currents, mT.
    pub field_mt: [f64; 3],
    /// The device's state.
    pub state: State,
    /// The world, if the scene has a robot or objects.
    pub world: Option<Sample>,
}

/// The firmware configuration of a device driving `rig`: its calibration
/// (mT per A), R, L and supply per axis, with the firmware's default limits,
/// slew, watchdog and thermal model.
pub fn device_config(rig: &coil::Rig) -> Config {
    let mut config = Config::default();
    let k = rig.mt_per_a();
    for (i, pair) in rig.axes().iter().enumerate() {
        let limit = config.limits_mt[i];
        let mt_per_a = k[i] as f32;
        config.coils[i] = CoilParams {
            mt_per_a,
            r_ohm: pair.r_ohm as f32,
            l_h: pair.l_h as f32,
            v_max: pair.v_supply_v as f32,
            // Trip at 120 % of the current of the axis limit, as the
            // firmware's reference configuration does.
            i_max: 1.2 * limit / mt_per_a,
            ..CoilParams::REFERENCE
        };
    }
    config
}

/// The whole simulated rig.
pub struct Simulator {
    device: Device<CAPACITY>,
    rig: coil::Rig,
    plants: [AxisPlant; 3],
    field_model: coil::FieldModel,
    world: Option<World>,
    tick: u64,
    dt_s: f64,
    sample_every: u64,
    /// The tick of the next recorded sample (a multiple of `sample_every`).
    next_sample: u64,
    /// Ticks between [`Simulator::drive`]'s heartbeats, and the tick of the
    /// next one (the smallest multiple of it not before the current tick).
    heartbeat_every: u64,
    next_heartbeat: u64,
    records: Vec<Record>,
    /// Which samples are kept in `records`, and how many samples have been
    /// taken (kept or not).
    keep: Keep,
    samples_taken: u64,
    /// Sequence numbers of [`Simulator::drive`]'s heartbeats, kept apart
    /// from [`Simulator::start_program`]'s (which count up from 1).
    heartbeat_seq: u16,
    /// Why the robot model stopped, if its integrator refused a step.
    world_error: Option<String>,
    /// The coil currents after every tick, while [`Simulator::log_currents`]
    /// asks for them (the benchmark replays worlds under them).
    current_log: Option<Vec<[f64; 3]>>,
    /// The currents at the end of each tick the world has not been advanced
    /// over yet (it sees them through [`TickCurrents`]), and the adaptive
    /// stepper's memory of its step sizes.
    pending: Vec<[f64; 3]>,
    /// The tick of `pending`'s first entry, and the currents at its start.
    pending_first: u64,
    before: [f64; 3],
    stepper: Stepper,
    /// Control ticks per step of a fixed-step world whose step is a whole
    /// number of ticks (else 1: the world is stepped every tick, splitting
    /// the tick itself into its steps).
    world_ticks: usize,
}

impl Simulator {
    /// A rig running `scene` (the default coil rig; a robot world when the
    /// scene has modules or objects). Output is zero at power-on.
    pub fn new(scene: &Scene) -> Result<Simulator, scene::SceneError> {
        let rig = coil::Rig::default();
        let config = device_config(&rig);
        Simulator::with_rig(scene, rig, config)
    }

    /// A rig running `scene` on the coils of `rig`, its device configured by
    /// `config` (the scene's `tick_hz` replaces the config's): for runs on
    /// other hardware, such as coils of another inductance or a device with
    /// other slew limits. Output is zero at power-on.
    pub fn with_rig(
        scene: &Scene,
        rig: coil::Rig,
        config: Config,
    ) -> Result<Simulator, scene::SceneError> {
        let config = Config {
            tick_hz: scene.tick_hz,
            ..config
        };
        let world = World::from_scene(scene)?;
        let has_world =
            !world.modules.is_empty() || world.cylinder.is_some() || world.wall.is_some();
        let field_model = scene.field_model.into();
        let dt_s = 1.0 / f64::from(config.tick_hz);
        let sample_every = ((SAMPLE_PERIOD_S / dt_s).round() as u64).max(1);
        let ratio = world.dt / dt_s;
        let world_ticks = if world.adaptive.is_none()
            && ratio >= 2.0
            && (ratio - ratio.round()).abs() < 1e-9 * ratio
        {
            ratio.round() as usize
        } else {
            1
        };
        Ok(Simulator {
            device: Device::new(config, IDENTITY),
            plants: rig.plants(),
            rig,
            field_model,
            world: has_world.then_some(world),
            tick: 0,
            dt_s,
            sample_every,
            next_sample: sample_every,
            heartbeat_every: ((HEARTBEAT_PERIOD_S * f64::from(config.tick_hz)) as u64).max(1),
            next_heartbeat: 0,
            records: Vec::new(),
            keep: Keep::All,
            samples_taken: 0,
            heartbeat_seq: 0x8000,
            world_error: None,
            current_log: None,
            pending: Vec::new(),
            pending_first: 0,
            before: [0.0; 3],
            stepper: Stepper::default(),
            world_ticks,
        })
    }

    /// The device tick now.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Control ticks per second.
    pub fn tick_hz(&self) -> u32 {
        self.device.config().tick_hz
    }

    /// The firmware core.
    pub fn device(&self) -> &Device<CAPACITY> {
        &self.device
    }

    /// Why the robot model stopped, if it did: its integrator refused a
    /// step. From then on the rig runs without a robot.
    pub fn world_error(&self) -> Option<&str> {
        self.world_error.as_deref()
    }

    /// Steps the adaptive world has taken and refused (zero with fixed
    /// steps).
    pub fn adaptive_steps(&self) -> crate::robot::world::adaptive::Stats {
        self.stepper.total()
    }

    /// The robot world, if the scene has one: as of the last tick after
    /// [`Simulator::advance`], [`Simulator::drive`] or
    /// [`Simulator::run_until_idle`] return (with adaptive stepping the world
    /// is advanced over batches of ticks, at least once per recorded sample).
    pub fn world(&self) -> Option<&World> {
        self.world.as_ref()
    }

    /// From now on, keeps the coil currents (A, per axis) after every tick,
    /// whatever advances it (uploads included), for
    /// [`Simulator::take_current_log`].
    pub fn log_currents(&mut self) {
        self.current_log.get_or_insert_with(Vec::new);
    }

    /// [`Simulator::log_currents`] with room for `ticks` entries taken at
    /// once, so that a long log is not copied as it grows.
    pub fn log_currents_for(&mut self, ticks: usize) {
        self.current_log.get_or_insert_with(Vec::new).reserve(ticks);
    }

    /// Ticks the firmware core alone, as [`Simulator::drive`] does (its
    /// heartbeats, every frame read and dropped) but with the coil currents
    /// it measures taken from `currents` (one entry per tick, from the
    /// current tick on) instead of the plants: the plants, the world and
    /// the records are left as they are. For the benchmark, which times
    /// the device beside the path it is part of.
    pub fn tick_device_alone(&mut self, currents: &[[f64; 3]]) {
        use helmsman_protocol::{frame, HostMessage};
        let mut wire = [0u8; MAX_FRAME_LEN];
        let mut measured = [0.0f32; 3];
        for c in currents {
            if self.tick == self.next_heartbeat {
                self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
                if let Ok(n) = frame::encode(self.heartbeat_seq, &HostMessage::Heartbeat, &mut wire)
                {
                    self.receive(&wire[..n]);
                }
            }
            std::hint::black_box(self.device.tick(self.tick, measured));
            measured = c.map(|x| sensed(x as f32));
            while self.pop_tx(&mut wire).is_some() {}
            self.tick += 1;
            if self.tick > self.next_heartbeat {
                self.next_heartbeat += self.heartbeat_every;
            }
        }
    }

    /// The currents kept since [`Simulator::log_currents`] (index: tick
    /// counted from then); logging goes on with an empty log.
    pub fn take_current_log(&mut self) -> Vec<[f64; 3]> {
        self.current_log
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Bytes from the host, received at the current tick.
    pub fn receive(&mut self, bytes: &[u8]) {
        self.device.receive(self.tick, bytes);
    }

    /// The next frame the device sends to the host, if any.
    pub fn pop_tx(&mut self, out: &mut [u8; MAX_FRAME_LEN]) -> Option<usize> {
        self.device.pop_tx(out)
    }

    /// Advances `ticks` control ticks.
    pub fn advance(&mut self, ticks: u64) {
        self.advance_batched(ticks);
        self.sync_world();
    }

    /// Advances `ticks` control ticks, leaving the world's batch open: the
    /// world catches up at the next recorded sample (every
    /// [`SAMPLE_PERIOD_S`]) or at the next call that brings it up to date.
    /// For a caller that advances a tick at a time and reads the world only
    /// through the records, as `hil-sim serve` does: the world then takes
    /// the same steps as in one long run, not one per call.
    pub fn advance_batched(&mut self, ticks: u64) {
        for _ in 0..ticks {
            self.step();
        }
    }

    /// Advances `ticks` control ticks as a quiet host would keep the link:
    /// a `Heartbeat` every [`HEARTBEAT_PERIOD_S`] of simulated time, and
    /// every frame the device sends read and dropped. Offline runs use this
    /// so that the device's link watchdog sees a live host.
    pub fn drive(&mut self, ticks: u64) {
        self.drive_ticks(ticks, false);
        self.sync_world();
    }

    /// [`Simulator::drive`] without bringing the world up to date, stopping
    /// early when `until_idle` and the device is idle or faulted; returns
    /// whether it stopped so.
    fn drive_ticks(&mut self, ticks: u64, until_idle: bool) -> bool {
        use helmsman_protocol::{frame, HostMessage};
        let mut wire = [0u8; MAX_FRAME_LEN];
        for _ in 0..ticks {
            // The step keeps `next_heartbeat` the first multiple of the
            // period from the current tick on: no division per tick.
            if self.tick == self.next_heartbeat {
                self.heartbeat_seq = self.heartbeat_seq.wrapping_add(1);
                if let Ok(n) = frame::encode(self.heartbeat_seq, &HostMessage::Heartbeat, &mut wire)
                {
                    self.receive(&wire[..n]);
                }
            }
            self.step();
            while self.pop_tx(&mut wire).is_some() {}
            if until_idle && matches!(self.device.state(), State::Idle | State::Faulted) {
                return true;
            }
        }
        false
    }

    /// Drives the rig (see [`Simulator::drive`]) until the device is idle or
    /// faulted (a program has ended and ramped down), or `max_ticks` have
    /// passed; returns whether it settled.
    pub fn run_until_idle(&mut self, max_ticks: u64) -> bool {
        let settled = self.drive_ticks(max_ticks, true);
        self.sync_world();
        settled
    }

    /// Advances the world over the ticks it has not seen yet, under their
    /// currents seen as continuous in time ([`TickCurrents`]). An adaptive
    /// world takes them in one call; a fixed-step world takes one call (one
    /// tick, or one step of several ticks, shorter at the end of a run),
    /// each sub-step under the currents at its midpoint, as the benchmark's
    /// replay of a recorded run does.
    fn sync_world(&mut self) {
        let (Some(world), n) = (self.world.as_mut(), self.pending.len()) else {
            return;
        };
        if n == 0 {
            return;
        }
        let currents = TickCurrents {
            tick_s: self.dt_s,
            first: self.pending_first,
            before: self.before,
            after: &self.pending,
        };
        let (rig, model) = (&self.rig, self.field_model);
        let result = if let Some(tol) = world.adaptive {
            let per_amp = |p: [f64; 3]| rig.per_amp(p, model);
            let end = world.time + n as f64 * self.dt_s;
            self.stepper
                .advance(world, end, &|t| currents.at(t), &per_amp, &tol)
                .map(|_| ())
        } else {
            // A whole step of several ticks is the scene's own, not n ticks
            // summed, so that the world does not split it in two by
            // rounding.
            let h = if self.world_ticks > 1 && n == self.world_ticks {
                world.dt
            } else {
                n as f64 * self.dt_s
            };
            let field = FieldOfCurrents::new(rig, model, currents);
            world.step_in_time(h, &|p, t| field.at(p, t))
        };
        if let Err(e) = result {
            // The robot model gave up; the device and the coils go on, as
            // a board's would, and the failure is kept to report.
            self.world = None;
            self.world_error = Some(e.to_string());
        }
        self.before = self.pending[n - 1];
        self.pending.clear();
    }

    fn step(&mut self) {
        let measured = self.plants.each_ref().map(|p| sensed(p.current() as f32));
        let out = self.device.tick(self.tick, measured);
        for (plant, v) in self.plants.iter_mut().zip(out.voltage_v) {
            plant.step(f64::from(v), self.dt_s);
        }
        let currents = self.plants.each_ref().map(AxisPlant::current);
        if let Some(log) = self.current_log.as_mut() {
            log.push(currents);
        }
        if let Some(world) = &self.world {
            // Applied by `sync_world`: a fixed-step world at once when its
            // step is complete, an adaptive one in batches.
            if self.pending.is_empty() {
                self.pending_first = self.tick;
            }
            self.pending.push(currents);
            if world.adaptive.is_none() && self.pending.len() == self.world_ticks {
                self.sync_world();
            }
        }
        self.tick += 1;
        if self.tick > self.next_heartbeat {
            self.next_heartbeat += self.heartbeat_every;
        }
        if self.tick == self.next_sample {
            self.next_sample += self.sample_every;
            // The world is brought up to date at every sample, kept or not,
            // so that it takes the same steps whatever is kept.
            self.sync_world();
            let taken = self.samples_taken;
            self.samples_taken += 1;
            if self.keep.keeps(taken) {
                let b = self
                    .rig
                    .field_t(currents, [0.0; 3], coil::FieldModel::Uniform);
                self.records.push(Record {
                    tick: self.tick,
                    setpoint_mt: out.setpoint_mt,
                    current_a: currents,
                    field_mt: b.map(|t| t * 1e3),
                    state: self.device.state(),
                    world: self.world.as_ref().map(World::sample),
                });
                self.keep.thin(&mut self.records);
            }
        }
    }

    /// Every recorded sample kept so far: one per [`SAMPLE_PERIOD_S`], or
    /// fewer as [`Simulator::keep_records`] says.
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Which samples to keep from now on (every one, as at the start, by
    /// default). For a run of unknown length, such as a served session:
    /// [`Keep::None`] when nothing reads them, [`Keep::AtMost`] to keep
    /// its memory bounded.
    pub fn keep_records(&mut self, keep: Keep) {
        if let Keep::None = keep {
            self.records = Vec::new();
        }
        self.keep = keep;
    }
}

/// Which recorded samples a [`Simulator`] keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// Every sample.
    All,
    /// None: the world still steps as in any run.
    None,
    /// Every sample until `limit` are kept, then every second one (those
    /// kept are thinned to every second, and only every second sample is
    /// taken from then on), then every fourth, and so on: the samples kept
    /// stay evenly spaced over the whole run, at most `limit` of them.
    /// `stride` is the spacing now, in samples (1 at the start).
    AtMost {
        /// The most samples kept (at least 2).
        limit: usize,
        /// Samples between two kept ones.
        stride: u64,
    },
}

impl Keep {
    /// At most `limit` samples (at least 2), evenly spaced.
    pub fn at_most(limit: usize) -> Keep {
        Keep::AtMost {
            limit: limit.max(2),
            stride: 1,
        }
    }

    /// Whether the sample numbered `taken` (from 0) is kept.
    fn keeps(&self, taken: u64) -> bool {
        match *self {
            Keep::All => true,
            Keep::None => false,
            Keep::AtMost { stride, .. } => taken % stride == 0,
        }
    }

    /// With [`Keep::AtMost`] and `records` over the limit, halves them
    /// (the first of each pair stays) and doubles the spacing.
    fn thin(&mut self, records: &mut Vec<Record>) {
        if let Keep::AtMost { limit, stride } = self {
            if records.len() > *limit {
                let mut i = 0;
                records.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                *stride = stride.saturating_mul(2);
            }
        }
    }
}

/// Smallest current the simulated current sensor resolves (A): it reads
/// zero below this. A real sensor's resolution is micro- to milliamperes;
/// without a floor, a current decaying to zero would pass through the
/// subnormal range of `f32` (and its square, in the thermal model, sooner),
/// which a desktop CPU computes with a microcode assist per operation: that
/// made the firmware core the simulator's costliest part.
pub const SENSOR_FLOOR_A: f32 = 1e-9;

/// What the simulated current sensor reads for a current `x` (A).
fn sensed(x: f32) -> f32 {
    if x.abs() < SENSOR_FLOOR_A {
        0.0
    } else {
        x
    }
}

/// Why [`Simulator::start_program`] could not start a program.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StartError {
    /// The device refused a request; `request` names which.
    #[error("the device refused {request}: {reason:?}")]
    Refused {
        /// The request that was refused.
        request: &'static str,
        /// The device's reason.
        reason: helmsman_protocol::NackReason,
    },
    /// The device did not answer a request with `Ack` or `Nack`.
    #[error("the device gave no reply to {0}")]
    NoReply(&'static str),
}

impl Simulator {
    /// Uploads `segments` as program 1 and starts it, through the device's
    /// own protocol engine (frames in, replies out), exactly as a host over
    /// a serial port would.
    pub fn start_program(
        &mut self,
        segments: &[helmsman_protocol::Segment],
    ) -> Result<(), StartError> {
        use helmsman_protocol::segment::program_checksum;
        use helmsman_protocol::{HostMessage, Start};
        const ID: u32 = 1;
        let mut seq = 0u16;
        let mut request = |sim: &mut Simulator, name: &'static str, m: HostMessage| {
            seq = seq.wrapping_add(1);
            sim.request(seq, name, &m)
        };
        let count = u16::try_from(segments.len()).unwrap_or(u16::MAX);
        request(
            self,
            "ProgramBegin",
            HostMessage::ProgramBegin {
                id: ID,
                segments: count,
                checksum: program_checksum(segments),
            },
        )?;
        for (index, segment) in segments.iter().enumerate() {
            let index = u16::try_from(index).unwrap_or(u16::MAX);
            request(
                self,
                "ProgramSegment",
                HostMessage::ProgramSegment {
                    index,
                    segment: *segment,
                },
            )?;
        }
        request(self, "ProgramCommit", HostMessage::ProgramCommit { id: ID })?;
        request(
            self,
            "Run",
            HostMessage::Run {
                id: ID,
                start: Start::Now,
            },
        )
    }

    /// Sends one request and waits (up to a few ticks) for its reply.
    fn request(
        &mut self,
        seq: u16,
        name: &'static str,
        message: &helmsman_protocol::HostMessage,
    ) -> Result<(), StartError> {
        use helmsman_protocol::frame::{self, Decoder};
        use helmsman_protocol::DeviceMessage;
        let mut wire = [0u8; MAX_FRAME_LEN];
        let n = frame::encode(seq, message, &mut wire).map_err(|_| StartError::NoReply(name))?;
        self.receive(&wire[..n]);
        let mut decoder = Decoder::new();
        for _ in 0..10 {
            while let Some(n) = self.pop_tx(&mut wire) {
                for &b in &wire[..n] {
                    if let Some(Ok(f)) = decoder.push::<DeviceMessage>(b) {
                        match f.message {
                            DeviceMessage::Ack if f.seq == seq => return Ok(()),
                            DeviceMessage::Nack(reason) if f.seq == seq => {
                                return Err(StartError::Refused {
                                    request: name,
                                    reason,
                                })
                            }
                            _ => {}
                        }
                    }
                }
            }
            // Replies are produced when the device handles the frame; one
            // tick is enough on this firmware, a few are allowed.
            self.step();
        }
        Err(StartError::NoReply(name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::{Segment, Waveform};

    /// A bounded keep thins its samples to an even spacing over the whole
    /// run and never holds more than its limit; keeping none holds none;
    /// and the world steps the same whatever is kept.
    #[test]
    fn kept_samples_are_bounded_evenly_spaced_and_change_nothing() {
        let scene = crate::scenes::load("crawl").unwrap();
        let segments = [Segment {
            duration_us: 1_000_000,
            repeat: 1,
            axes: [
                Waveform::ZERO,
                Waveform::square(10.0, 2.0, 0.0),
                Waveform::square(10.0, 2.0, 90.0),
            ],
        }];
        let run = |keep: Keep| {
            let mut sim = Simulator::new(&scene).unwrap();
            sim.keep_records(keep);
            sim.start_program(&segments).unwrap();
            let mut most = 0;
            for _ in 0..130 {
                sim.drive(1000);
                most = most.max(sim.records().len());
            }
            let end = sim.world().unwrap().sample();
            (sim.records().to_vec(), most, end)
        };
        let (all, _, end_all) = run(Keep::All);
        let (none, most_none, end_none) = run(Keep::None);
        let (some, most_some, end_some) = run(Keep::at_most(10));
        assert!(all.len() > 1000, "{}", all.len());
        assert_eq!((none.len(), most_none), (0, 0));
        // 1300 samples into at most 10: every 256th, from the first on.
        assert!(most_some <= 10, "{most_some}");
        let ticks: Vec<u64> = some.iter().map(|r| r.tick).collect();
        let every = ticks[1] - ticks[0];
        assert_eq!(ticks[0], all[0].tick);
        assert_eq!(every, 256 * (all[1].tick - all[0].tick), "{ticks:?}");
        assert!(ticks.windows(2).all(|w| w[1] - w[0] == every), "{ticks:?}");
        // The kept records are the full run's, sample for sample.
        for r in &some {
            let full = all.iter().find(|a| a.tick == r.tick).unwrap();
            assert_eq!(r.world, full.world);
        }
        assert!(all.len() as u64 / 256 + 1 >= some.len() as u64);
        assert_eq!(end_all, end_none);
        assert_eq!(end_all, end_some);
    }

    #[test]
    fn samples_fall_on_whole_periods_however_the_ticks_are_advanced() {
        let scene = crate::scenes::load("coil-only").unwrap();
        let mut sim = Simulator::new(&scene).unwrap();
        // Calls of every size, and ones that end mid-period.
        for n in [1, 7, 93, 250, 1, 1, 3000, 49] {
            sim.drive(n);
            sim.advance(n);
            sim.advance_batched(n);
        }
        let every = sim.sample_every;
        assert_eq!(sim.records().len() as u64, sim.tick() / every);
        for (k, r) in sim.records().iter().enumerate() {
            assert_eq!(r.tick, (k as u64 + 1) * every);
        }
    }

    #[test]
    fn a_driven_program_keeps_the_link_alive_through_its_heartbeats() {
        // 5 s of a held field, driven for 3 s (six times the 0.5 s
        // watchdog): only the heartbeats of `drive` keep the device from
        // ramping down.
        let scene = crate::scenes::load("coil-only").unwrap();
        let mut sim = Simulator::new(&scene).unwrap();
        let held = [Segment {
            duration_us: 5_000_000,
            repeat: 1,
            axes: [Waveform::constant(10.0), Waveform::ZERO, Waveform::ZERO],
        }];
        sim.start_program(&held).unwrap();
        for n in [1, 999, 1000, 1001, 7000, 20_000] {
            sim.drive(n);
        }
        assert_eq!(sim.device().state(), State::Running);
        assert!(sim.device().fault().is_none());
        // Without them the same device falls silent and ramps down.
        let mut quiet = Simulator::new(&scene).unwrap();
        quiet.start_program(&held).unwrap();
        quiet.advance(10_000);
        assert_ne!(quiet.device().state(), State::Running);
    }

    #[test]
    fn a_slower_tick_plays_the_same_program_in_the_same_time() {
        // A ramp then a held field, at the board's tick and at 1 kHz: the
        // records fall every 10 ms at both, the program ends at the same
        // time, and the field follows the same ramp to within what one
        // slower tick of the slew limit and the current loop's lag allow.
        let program = [
            Segment {
                duration_us: 100_000,
                repeat: 1,
                axes: [Waveform::ZERO, Waveform::constant(20.0), Waveform::ZERO],
            },
            Segment {
                duration_us: 200_000,
                repeat: 1,
                axes: [Waveform::ZERO, Waveform::ZERO, Waveform::constant(-10.0)],
            },
        ];
        let run = |tick_hz: u32| {
            let scene = Scene {
                tick_hz,
                ..crate::scenes::load("coil-only").unwrap()
            };
            let mut sim = Simulator::new(&scene).unwrap();
            assert_eq!(sim.tick_hz(), tick_hz);
            sim.start_program(&program).unwrap();
            assert!(sim.run_until_idle(u64::from(tick_hz)));
            let end_s = sim.tick() as f64 / f64::from(tick_hz);
            (end_s, sim.records().to_vec())
        };
        let (fast_end, fast) = run(10_000);
        let (slow_end, slow) = run(1_000);
        assert!(
            (fast_end - slow_end).abs() < 0.02,
            "{fast_end} s vs {slow_end} s"
        );
        for (a, b) in fast.iter().zip(&slow) {
            assert_eq!(a.tick * 1_000 / 10_000, b.tick, "a record every 10 ms");
            for axis in 0..3 {
                let (fa, fb) = (a.field_mt[axis], b.field_mt[axis]);
                // 500 mT/s: 0.5 mT per 1 ms tick, and the loops' lag.
                assert!(
                    (fa - fb).abs() < 1.5,
                    "tick {} at 1 kHz, axis {axis}: {fa} vs {fb}",
                    b.tick
                );
            }
        }
        let peak = |r: &[Record]| r.iter().map(|r| r.field_mt[1]).fold(0.0, f64::max);
        assert!(peak(&fast) > 19.0 && peak(&slow) > 19.0);
    }
}
