//! The runs of `hil-sim bench`: per demonstration scene, the firmware path
//! once, a converged reference checked against half its resolution, the
//! table of fidelities, the shipped simulator path, the Pareto front and the
//! slope of error against step.

use serde::Serialize;

use crate::integrate::{Integrator, Sdirk2};
use crate::robot::world::adaptive::Pair;
use crate::scene::{self, Scene};
use crate::sim::Simulator;

use super::clock::Stopwatch;
use super::coil_log::{self, CoilLog};
use super::compare::{self, errors, mark_pareto, Errors, Metric, Row};
use super::order::{self, Order};
use super::replay::{energy_drift, replay, Fidelity, Outcome};
use super::track::Track;

/// The demonstration scenes of physics.md §3 with their example scripts.
pub const SCENES: [(&str, &str); 8] = [
    (
        "switching",
        include_str!("../../../examples/switching.toml"),
    ),
    ("crawl", include_str!("../../../examples/crawl.toml")),
    ("rotate", include_str!("../../../examples/rotate.toml")),
    ("l-path", include_str!("../../../examples/l-path.toml")),
    ("swim", include_str!("../../../examples/swim.toml")),
    ("push", include_str!("../../../examples/push.toml")),
    ("stent", include_str!("../../../examples/stent.toml")),
    ("logic", include_str!("../../../examples/logic.toml")),
];

/// Simulated time after a program's end that every run keeps going (s), as
/// `hil-sim run` does by default.
pub const SETTLE_S: f64 = 0.5;

/// What to run.
#[derive(Debug, Clone)]
pub struct Plan {
    /// World steps of the table (s).
    pub dts: Vec<f64>,
    /// Whether both field models are run (else only the scene's own).
    pub both_fields: bool,
    /// Reference step as a fraction of the control tick (the reference is
    /// checked against twice this step).
    pub reference_divisor: u32,
    /// Steps of the convergence-order measurement (s) and its reference.
    pub order_dts: Vec<f64>,
    /// Reference step of the order measurement (s).
    pub order_reference_dt: f64,
    /// Methods and tolerances of the adaptive stepping rows (scenes it
    /// covers).
    pub tolerances: Vec<(Pair, f64)>,
    /// Control ticks (Hz) of the simulator rows, beside the scene's own.
    pub tick_rates: Vec<u32>,
}

impl Plan {
    /// The full table (a few minutes on a shared two-core machine).
    pub fn full() -> Plan {
        Plan {
            dts: vec![2.5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2],
            both_fields: true,
            reference_divisor: 8,
            order_dts: vec![1.6e-3, 8e-4, 4e-4, 2e-4],
            order_reference_dt: 1e-5,
            tolerances: [1e-3, 1e-4, 1e-5, 1e-6]
                .map(|tol| (Pair::Ros23, tol))
                .into_iter()
                .chain([1e-5, 1e-6, 1e-7, 1e-8, 1e-9].map(|tol| (Pair::Ros34pw2, tol)))
                .collect(),
            tick_rates: vec![10_000, 5_000, 2_000, 1_000],
        }
    }

    /// A smoke run: three steps, the scene's field model, a coarser
    /// reference.
    pub fn quick() -> Plan {
        Plan {
            dts: vec![1e-4, 1e-3, 1e-2],
            both_fields: false,
            reference_divisor: 2,
            order_dts: vec![1.6e-3, 8e-4, 4e-4],
            order_reference_dt: 5e-5,
            tolerances: vec![(Pair::Ros23, 1e-4), (Pair::Ros34pw2, 1e-6)],
            tick_rates: Vec::new(),
        }
    }
}

/// The reference of a scene and its own convergence check.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// The reference's fidelity.
    pub fidelity: &'static str,
    /// Its integrator.
    pub integrator: &'static str,
    /// Its field model.
    pub field_model: &'static str,
    /// Its step (s).
    pub dt_s: f64,
    /// The same run at twice the step against it: the reference's own
    /// error is well below these.
    pub check_at_twice_dt: Errors,
    /// Wall-clock time of the reference run (s).
    pub wall_s: f64,
    /// CPU time of the reference run (s).
    pub cpu_s: f64,
}

/// The firmware path of a scene: the firmware core and the coil plant at
/// the control tick, no world.
#[derive(Debug, Clone, Serialize)]
pub struct Firmware {
    /// Control ticks per second.
    pub tick_hz: u32,
    /// Simulated time (s).
    pub sim_s: f64,
    /// Wall-clock time (s).
    pub wall_s: f64,
    /// CPU time of the thread that ran it (s).
    pub cpu_s: f64,
    /// Real-time factor of the firmware path alone on one core, sim_s /
    /// cpu_s.
    pub rtf: f64,
    /// CPU time per control tick of the firmware path (ns).
    pub ns_per_tick: f64,
    /// CPU time per control tick of the firmware core alone, `Device::tick`
    /// over the same ticks fed the recorded currents (ns), timed in the
    /// same run.
    pub device_ns_per_tick: f64,
}

/// The slope of error against step of one integrator in one scene.
#[derive(Debug, Clone, Serialize)]
pub struct SceneOrder {
    /// The integrator.
    pub integrator: &'static str,
    /// The field model of the rows used.
    pub field_model: &'static str,
    /// Slope of log(error by the scene's metric) against log(dt).
    pub slope: Option<f64>,
    /// The rows' (dt, error) pairs used.
    pub points: Vec<(f64, f64)>,
}

/// The world path's fixed-step RK4 against the floor (`bench::floor`) at
/// one step, timed in the same run.
#[derive(Debug, Clone, Serialize)]
pub struct FloorCheck {
    /// The step (s).
    pub dt_s: f64,
    /// Real-time factor of the world path's RK4 row (uniform field).
    pub world_rtf: f64,
    /// Real-time factor of the floor.
    pub floor_rtf: f64,
    /// How many times the floor's cost the world path takes.
    pub world_over_floor: f64,
    /// The floor's end state against the world path's.
    pub agreement: Errors,
}

/// One scene's part of the report.
#[derive(Debug, Clone, Serialize)]
pub struct SceneReport {
    /// Scene name.
    pub scene: String,
    /// The error the Pareto front is judged by.
    pub metric: Metric,
    /// The firmware path's cost.
    pub firmware: Firmware,
    /// The reference.
    pub reference: Reference,
    /// The table: world path rows (under the currents recorded at the
    /// board's tick), then the simulator path at the scene's own fidelity,
    /// one row per control tick.
    pub rows: Vec<Row>,
    /// Whether the scene's own fidelity (world path) is on the front.
    pub default_on_front: bool,
    /// The rows on the front, fastest first: (fidelity, integrator, field, dt).
    pub front: Vec<(String, String, String, f64)>,
    /// Slope of error against step per integrator.
    pub orders: Vec<SceneOrder>,
    /// The world path's RK4 rows against the floor, where the scene has
    /// one (free units only).
    pub floor: Vec<FloorCheck>,
}

/// The L-path target: 1000x real time with at most 0.1 mm final-position
/// error against the reference.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    /// Required real-time factor.
    pub rtf: f64,
    /// Largest final-position error (mm).
    pub pos_err_mm: f64,
    /// World-path rows that meet both.
    pub met_by_world: Vec<TargetRow>,
    /// World-path rows that meet both counting the firmware path's cost
    /// (measured apart, at the board's tick).
    pub met_with_firmware: Vec<TargetRow>,
    /// Simulator rows (firmware, plant and world, measured together) that
    /// meet both.
    pub met_by_simulator: Vec<TargetRow>,
    /// The firmware path's own real-time factor.
    pub firmware_rtf: f64,
}

/// A row that meets the L-path target.
#[derive(Debug, Clone, Serialize)]
pub struct TargetRow {
    /// Robot model level.
    pub fidelity: String,
    /// Integrator, with the tolerance of adaptive stepping.
    pub integrator: String,
    /// Field model.
    pub field_model: String,
    /// World step (s; the mean step with adaptive stepping).
    pub dt_s: f64,
    /// Control tick of the currents (Hz).
    pub tick_hz: u32,
    /// The real-time factor the target was judged by.
    pub rtf: f64,
    /// Final-position error (mm).
    pub pos_err_mm: f64,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Whether this was the quick plan.
    pub quick: bool,
    /// Per scene.
    pub scenes: Vec<SceneReport>,
    /// Convergence order of each integrator on the unit's own equation.
    pub integrator_orders: Vec<Order>,
    /// The L-path target, if the L path was run.
    pub l_path_target: Option<Target>,
}

fn scene_and_program(name: &str) -> anyhow::Result<(Scene, Vec<helmsman_protocol::Segment>)> {
    Ok((crate::scenes::load(name)?, program(name)?))
}

/// The segments of the example script of the demonstration scene `name`
/// (one of [`SCENES`]).
pub fn program(name: &str) -> anyhow::Result<Vec<helmsman_protocol::Segment>> {
    let text = SCENES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| anyhow::anyhow!("no example script for scene {name}"))?;
    let program = helmsman_gait::parse_str(text, name).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(program.segments)
}

/// Records the firmware path of `segments` with the tick budget `hil-sim
/// run` uses (the program's length plus 10 s) and [`SETTLE_S`].
pub fn record(segments: &[helmsman_protocol::Segment]) -> anyhow::Result<CoilLog> {
    let hz = f64::from(helmsman_firmware::Config::default().tick_hz);
    let length: f64 = segments
        .iter()
        .map(|s| s.duration_us as f64 * s.repeat as f64 / 1e6)
        .sum();
    Ok(coil_log::record(
        segments,
        ((length + 10.0) * hz) as u64,
        (SETTLE_S * hz) as u64,
    )?)
}

/// Runs the shipped simulator on `scene` exactly as `hil-sim run` does and
/// returns its end state; as long as [`record`]'s run, at the scene's own
/// control tick.
pub fn simulator_run(
    scene: &Scene,
    segments: &[helmsman_protocol::Segment],
    log: &CoilLog,
) -> anyhow::Result<Outcome> {
    let started = Stopwatch::start();
    let mut sim = Simulator::new(scene)?;
    sim.start_program(segments)?;
    // Step for step the recorded run: the recording knows when the device
    // went idle, so the simulator runs as long (the same ticks at the
    // recording's tick; to the nearest tick at another).
    let (hz, log_hz) = (u64::from(sim.tick_hz()), u64::from(log.tick_hz));
    let ticks = (log.currents.len() as u64 * hz + log_hz / 2) / log_hz;
    // In chunks that end on the track's marks (whole ticks at every tick
    // rate the bench uses); the device ticks as in one call.
    let mut track = Track::new();
    while sim.tick() < ticks {
        let mark = (track.next_s() * hz as f64).round() as u64;
        sim.drive(mark.clamp(sim.tick() + 1, ticks) - sim.tick());
        if let Some(world) = sim.world() {
            track.note(world);
        }
    }
    let took = started.elapsed();
    let world = sim
        .world()
        .ok_or_else(|| anyhow::anyhow!("scene {} has no world", scene.name))?;
    let mut outcome = Outcome::of(
        world,
        sim.tick() as f64 / f64::from(sim.tick_hz()),
        took,
        sim.adaptive_steps().accepted,
    );
    outcome.track = track;
    Ok(outcome)
}

/// The reference fidelity: dynamic, the exact field, RK4 (the higher
/// order) at `dt`.
fn reference_fidelity(dt: f64, integrator: Integrator) -> Fidelity {
    Fidelity {
        fidelity: scene::Fidelity::Dynamic,
        integrator,
        dt_s: dt,
        field_model: scene::FieldModel::Exact,
        adaptive: None,
    }
}

/// CPU time a row's runs add up to before its timing is taken as settled
/// (s), and the most runs of one row. Rows of a few milliseconds are run up
/// to twenty times: with five, the best of them still moved by 20 % between
/// runs of the bench, enough to move a default on or off its front.
const TIMING_BUDGET_S: f64 = 0.3;
const TIMING_RUNS: usize = 20;

/// A run whose timing [`best_of`] keeps the fastest of.
trait Timed {
    /// Its CPU and wall-clock times (s).
    fn times(&mut self) -> (&mut f64, &mut f64);
}

impl Timed for Outcome {
    fn times(&mut self) -> (&mut f64, &mut f64) {
        (&mut self.cpu_s, &mut self.wall_s)
    }
}

impl Timed for CoilLog {
    fn times(&mut self) -> (&mut f64, &mut f64) {
        (&mut self.cpu_s, &mut self.wall_s)
    }
}

/// Runs `run` once, then again while the runs have taken less than
/// [`TIMING_BUDGET_S`] of CPU (at most [`TIMING_RUNS`] in all), and keeps the
/// fastest. The runs are deterministic, so only the timing differs between
/// them; the fastest is the one least disturbed by the rest of the machine.
fn best_of<T: Timed, E>(mut run: impl FnMut() -> Result<T, E>) -> Result<T, E> {
    let mut best = run()?;
    let mut spent = *best.times().0;
    for _ in 1..TIMING_RUNS {
        if spent >= TIMING_BUDGET_S {
            break;
        }
        let mut again = run()?;
        let cpu = *again.times().0;
        spent += cpu;
        // The runs are alike but for their timings: the fastest is kept
        // whole (with every timing it made).
        if cpu < *best.times().0 {
            best = again;
        }
    }
    Ok(best)
}

/// Runs one scene.
pub fn run_scene(name: &str, plan: &Plan) -> anyhow::Result<SceneReport> {
    let (scene, segments) = scene_and_program(name)?;
    let log = best_of(|| record(&segments))?;
    let firmware = Firmware {
        tick_hz: log.tick_hz,
        sim_s: log.duration_s(),
        wall_s: log.wall_s,
        cpu_s: log.cpu_s,
        rtf: if log.cpu_s > 0.0 {
            log.duration_s() / log.cpu_s
        } else {
            0.0
        },
        ns_per_tick: log.cpu_s / log.currents.len().max(1) as f64 * 1e9,
        device_ns_per_tick: log.device_cpu_s / log.currents.len().max(1) as f64 * 1e9,
    };
    let firmware_s_per_s = log.cpu_s / log.duration_s();

    // The reference: RK4 where it accepts the step throughout, else SDIRK2.
    let ref_dt = log.tick_s() / f64::from(plan.reference_divisor);
    let mut reference = None;
    for integrator in [Integrator::Rk4, Integrator::Sdirk2(Sdirk2::default())] {
        let fid = reference_fidelity(ref_dt, integrator);
        if let Ok(r) = replay(&scene, &log, &fid) {
            reference = Some((fid, r));
            break;
        }
    }
    let (ref_fid, reference) =
        reference.ok_or_else(|| anyhow::anyhow!("{name}: no integrator ran the reference"))?;
    let check_fid = Fidelity {
        dt_s: 2.0 * ref_dt,
        ..ref_fid
    };
    let check = replay(&scene, &log, &check_fid)
        .map_err(|e| anyhow::anyhow!("{name}: reference check at twice the step: {e}"))?;
    let reference_info = Reference {
        fidelity: ref_fid.level_name(),
        integrator: ref_fid.integrator_name(),
        field_model: ref_fid.field_name(),
        dt_s: ref_dt,
        check_at_twice_dt: errors(&check, &reference),
        wall_s: reference.wall_s,
        cpu_s: reference.cpu_s,
    };

    let own = Fidelity::of(&scene);
    let fields = if plan.both_fields {
        vec![scene::FieldModel::Uniform, scene::FieldModel::Exact]
    } else {
        vec![scene.field_model]
    };
    let mut fids = Vec::new();
    for &field_model in &fields {
        for &dt_s in &plan.dts {
            for integrator in [Integrator::Sdirk2(Sdirk2::default()), Integrator::Rk4] {
                fids.push(Fidelity {
                    fidelity: scene::Fidelity::Dynamic,
                    integrator,
                    dt_s,
                    field_model,
                    adaptive: None,
                });
            }
            if !scene.has(scene::Model::Cylinder) {
                fids.push(Fidelity {
                    fidelity: scene::Fidelity::QuasiStatic,
                    integrator: Integrator::default(),
                    dt_s,
                    field_model,
                    adaptive: None,
                });
            }
        }
        // Error-controlled stepping, where the scene's models allow it.
        if !scene::NOT_STEPPED_ADAPTIVELY.iter().any(|m| scene.has(*m)) {
            for &(pair, tol) in &plan.tolerances {
                fids.push(Fidelity {
                    fidelity: scene::Fidelity::Dynamic,
                    // Unused with adaptive stepping; the scene's own, so
                    // that a scene whose default is one of these rows
                    // finds it here rather than running it twice.
                    integrator: scene.integrator,
                    dt_s: scene.dt_s,
                    field_model,
                    adaptive: Some((pair, tol)),
                });
            }
        }
    }
    if !fids.contains(&own) {
        fids.push(own);
    }
    let mut rows = Vec::new();
    let mut world_runs = Vec::new();
    for fid in &fids {
        let mut row = match best_of(|| replay(&scene, &log, fid)) {
            Ok(run) => {
                let mut row = Row::of(name, fid, &run, &errors(&run, &reference), firmware_s_per_s);
                // The energy balance is bookkeeping, not the answer: kept
                // in one more run of the row, outside the timed ones.
                row.energy_drift = energy_drift(&scene, &log, fid).ok().flatten();
                world_runs.push((*fid, run));
                row
            }
            Err(e) => Row::failed(name, fid, e.to_string()),
        };
        row.default = *fid == own;
        rows.push(row);
    }
    let metric = Metric::of_scene(name);
    mark_pareto(&mut rows, metric);
    let default_on_front = rows.iter().any(|r| r.default && r.pareto);
    let mut front: Vec<&Row> = rows.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| b.rtf.total_cmp(&a.rtf));
    let front = front
        .iter()
        .map(|r| {
            (
                r.fidelity.to_string(),
                r.integrator_label(),
                r.field_model.to_string(),
                r.dt_s,
            )
        })
        .collect();

    let mut orders = Vec::new();
    for integrator in ["sdirk2", "rk4"] {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| {
                r.fidelity == "dynamic"
                    && r.integrator == integrator
                    && r.field_model == ref_fid.field_name()
            })
            .map(|r| (r.dt_s, r.error_by(metric)))
            .collect();
        orders.push(SceneOrder {
            integrator: if integrator == "rk4" { "rk4" } else { "sdirk2" },
            field_model: ref_fid.field_name(),
            slope: compare::slope(&points),
            points,
        });
    }

    // The floor beside each RK4 row of the uniform field that ran. Not on
    // the front: it is the same answer as its world row.
    let mut floor = Vec::new();
    for (fid, world) in &world_runs {
        let plain = fid.fidelity == scene::Fidelity::Dynamic
            && fid.integrator == Integrator::Rk4
            && fid.field_model == scene::FieldModel::Uniform
            && fid.adaptive.is_none();
        if !plain || super::floor::unsupported(&scene).is_some() {
            continue;
        }
        let run = best_of(|| {
            super::floor::run(&scene, &log, fid.dt_s).ok_or(anyhow::anyhow!("no floor"))
        })?;
        let mut row = Row::of(name, fid, &run, &errors(&run, &reference), firmware_s_per_s);
        row.path = "floor";
        let world_rtf = world.sim_s / world.cpu_s;
        floor.push(FloorCheck {
            dt_s: fid.dt_s,
            world_rtf,
            floor_rtf: row.rtf,
            world_over_floor: row.rtf / world_rtf,
            agreement: errors(&run, world),
        });
        rows.push(row);
    }

    // The shipped path: firmware, plant and world per control tick, at the
    // scene's own tick and the plan's others. They are measured, not put on
    // a front: a slower tick's error against the reference does not shrink
    // with the tick (docs/benchmarks/history.md), so a slower tick that lands closer does
    // so by chance.
    let mut ticks = plan.tick_rates.clone();
    if !ticks.contains(&scene.tick_hz) {
        ticks.push(scene.tick_hz);
    }
    for tick_hz in ticks {
        let at_tick = Scene {
            tick_hz,
            ..scene.clone()
        };
        let mut row = match best_of(|| simulator_run(&at_tick, &segments, &log)) {
            Ok(run) => Row::of(name, &own, &run, &errors(&run, &reference), 0.0),
            Err(e) => Row::failed(name, &own, e.to_string()),
        };
        row.path = "simulator";
        row.tick_hz = tick_hz;
        row.rtf_with_firmware = row.rtf;
        row.default = tick_hz == scene.tick_hz;
        rows.push(row);
    }

    Ok(SceneReport {
        scene: name.into(),
        metric,
        firmware,
        reference: reference_info,
        rows,
        default_on_front,
        front,
        orders,
        floor,
    })
}

/// Runs every scene named in `names` (all of [`SCENES`] when empty).
pub fn run(names: &[String], plan: &Plan, quick: bool) -> anyhow::Result<Report> {
    let mut scenes = Vec::new();
    for (name, _) in SCENES {
        if names.is_empty() || names.iter().any(|n| n == name) {
            scenes.push(run_scene(name, plan)?);
        }
    }
    let integrator_orders = order::measure(&plan.order_dts, plan.order_reference_dt);
    let l_path_target = scenes.iter().find(|s| s.scene == "l-path").map(target);
    Ok(Report {
        quick,
        scenes,
        integrator_orders,
        l_path_target,
    })
}

fn target(s: &SceneReport) -> Target {
    const RTF: f64 = 1000.0;
    const POS_MM: f64 = 0.1;
    let list = |path: &str, rtf_of: fn(&Row) -> f64| {
        s.rows
            .iter()
            .filter(|r| r.path == path && r.error.is_none())
            .filter(|r| rtf_of(r) >= RTF && r.error_by(Metric::PosErrMm) <= POS_MM)
            .map(|r| TargetRow {
                fidelity: r.fidelity.to_string(),
                integrator: r.integrator_label(),
                field_model: r.field_model.to_string(),
                dt_s: r.dt_s,
                tick_hz: r.tick_hz,
                rtf: rtf_of(r),
                pos_err_mm: r.pos_err_mm.unwrap_or(f64::NAN),
            })
            .collect()
    };
    Target {
        rtf: RTF,
        pos_err_mm: POS_MM,
        met_by_world: list("world", |r| r.rtf),
        met_with_firmware: list("world", |r| r.rtf_with_firmware),
        met_by_simulator: list("simulator", |r| r.rtf),
        firmware_rtf: s.firmware.rtf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use helmsman_protocol::{Segment, Waveform};

    /// The simulator and the replay of its recorded currents at the
    /// scene's own fidelity, for 0.2 s of +By 24 mT (which snaps the unit
    /// open, so that the comparison is not of idle runs).
    fn simulator_and_replay_of_a_snap(scene: &Scene) -> (Outcome, Outcome, CoilLog) {
        let segments = [Segment {
            duration_us: 200_000,
            repeat: 1,
            axes: [Waveform::ZERO, Waveform::constant(24.0), Waveform::ZERO],
        }];
        let log = record(&segments).unwrap();
        let sim = simulator_run(scene, &segments, &log).unwrap();
        let world = replay(scene, &log, &Fidelity::of(scene)).unwrap();
        (sim, world, log)
    }

    #[test]
    fn replay_at_the_control_tick_is_the_simulator_bit_for_bit() {
        // The scene at its fixed step (its own default is adaptive).
        let mut scene = crate::scenes::load("switching").unwrap();
        scene.adaptive = None;
        let (sim, world, log) = simulator_and_replay_of_a_snap(&scene);
        assert_eq!(Fidelity::of(&scene).dt_s, log.tick_s());
        assert_eq!(world.end, sim.end);
        assert_eq!(world.snaps, sim.snaps);
        assert_eq!(sim.snaps.len(), 1);
        let e = errors(&world, &sim);
        assert_eq!((e.pos_err_mm, e.switch_time_err_s), (0.0, Some(0.0)));
    }

    #[test]
    fn a_world_step_of_several_ticks_is_the_replay_bit_for_bit() {
        let mut scene = crate::scenes::load("switching").unwrap();
        scene.adaptive = None;
        scene.dt_s = 5e-4;
        let (sim, world, _) = simulator_and_replay_of_a_snap(&scene);
        assert_eq!(world.end, sim.end);
        assert_eq!(world.snaps, sim.snaps);
        assert_eq!(sim.snaps.len(), 1);
    }

    #[test]
    fn the_simulator_steps_an_adaptive_world_as_a_replay_in_batches_does() {
        // The simulator advances the world once per sample period under the
        // currents of the ticks since the last: the same calls on the
        // recorded currents give the same world to the bit. The replay in
        // one call takes other step ends, so it agrees only to the
        // tolerance's order.
        use crate::robot::world::{adaptive::Stepper, World};
        // The L path's robot crawling with Bz a quarter period late.
        let scene = crate::scenes::load("l-path").unwrap();
        assert!(scene.adaptive.is_some());
        let axes = [
            Waveform::ZERO,
            Waveform::square(10.0, 2.0, 0.0),
            Waveform::square(10.0, 2.0, -90.0),
        ];
        let segments = [Segment {
            duration_us: 2_000_000,
            repeat: 1,
            axes,
        }];
        let log = record(&segments).unwrap();
        let sim = simulator_run(&scene, &segments, &log).unwrap();

        let mut world = World::from_scene(&scene).unwrap();
        let tol = world.adaptive.unwrap();
        let (rig, model) = (crate::coil::Rig::default(), scene.field_model.into());
        let per_amp = |p: [f64; 3]| rig.per_amp(p, model);
        let batch = (crate::sim::SAMPLE_PERIOD_S / log.tick_s()).round() as usize;
        let mut stepper = Stepper::default();
        for (k, chunk) in log.currents.chunks(batch).enumerate() {
            let first = k * batch;
            let currents = crate::coil::between::TickCurrents {
                tick_s: log.tick_s(),
                first: first as u64,
                before: first.checked_sub(1).map_or([0.0; 3], |i| log.currents[i]),
                after: chunk,
            };
            let end = world.time + chunk.len() as f64 * log.tick_s();
            stepper
                .advance(&mut world, end, &|t| currents.at(t), &per_amp, &tol)
                .unwrap();
        }
        assert_eq!(world.sample(), sim.end);

        let whole = replay(&scene, &log, &Fidelity::of(&scene)).unwrap();
        let moved = {
            let m = &sim.end.modules[0];
            (m.x_m - 0.02).hypot(m.y_m - 0.02)
        };
        let e = errors(&whole, &sim);
        assert!(moved > 1e-3, "the gait crawls: {moved} m");
        assert!(e.pos_err_mm < 0.05, "{e:?} after {moved} m");
        assert!(
            sim.steps > 0 && sim.steps < log.currents.len() as u64 / 4,
            "{}",
            sim.steps
        );
    }
}
