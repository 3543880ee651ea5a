//! The world stepped directly under the field of recorded coil currents, at
//! a chosen fidelity.

use super::clock::{Elapsed, Stopwatch};

use serde::Serialize;

use crate::coil::between::FieldOfCurrents;
use crate::coil::Rig;
use crate::integrate::Integrator;
use crate::robot::unit::dynamics::{acceleration, mechanical_energy};
use crate::robot::unit::{Snap, UnitState};
use crate::robot::world::adaptive::{Pair, Stepper, Tolerance};
use crate::robot::world::{Pose, Sample, StepError, World};
use crate::scene::{self, Scene};

use super::track::Track;
use super::CoilLog;

/// One point of the speed–accuracy trade.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fidelity {
    /// Robot model level: tilt angle integrated in time or relaxed.
    pub fidelity: scene::Fidelity,
    /// Integrator of the tilt angle (unused at quasi-static fidelity).
    pub integrator: Integrator,
    /// World step (s).
    pub dt_s: f64,
    /// Field model at the robot.
    pub field_model: scene::FieldModel,
    /// Error-controlled stepping by this method at this tolerance instead
    /// of `integrator` at `dt_s` (see [`crate::robot::world::adaptive`]).
    pub adaptive: Option<(Pair, f64)>,
}

impl Fidelity {
    /// The fidelity a scene file asks for.
    pub fn of(scene: &Scene) -> Fidelity {
        Fidelity {
            fidelity: scene.fidelity,
            integrator: scene.integrator,
            dt_s: scene.dt_s,
            field_model: scene.field_model,
            adaptive: scene.adaptive.map(|a| (a.method, a.tol)),
        }
    }

    /// `scene` with this fidelity.
    pub fn apply(&self, scene: &Scene) -> Scene {
        let mut s = scene.clone();
        s.fidelity = self.fidelity;
        s.integrator = self.integrator;
        s.dt_s = self.dt_s;
        s.field_model = self.field_model;
        s.adaptive = self.adaptive.map(|(method, tol)| scene::AdaptiveSpec {
            method,
            tol,
            max_step_s: scene
                .adaptive
                .map_or(Tolerance::default().max_step_s, |a| a.max_step_s),
        });
        s
    }

    /// Short name of the robot model level.
    pub fn level_name(&self) -> &'static str {
        match self.fidelity {
            scene::Fidelity::Dynamic => "dynamic",
            scene::Fidelity::QuasiStatic => "quasi-static",
        }
    }

    /// The integrator's name, or `-` where none is used.
    pub fn integrator_name(&self) -> &'static str {
        use crate::integrate::Method as _;
        match (self.fidelity, self.adaptive) {
            (scene::Fidelity::Dynamic, Some((pair, _))) => pair.name(),
            (scene::Fidelity::Dynamic, None) => self.integrator.name(),
            (scene::Fidelity::QuasiStatic, _) => "-",
        }
    }

    /// Short name of the field model.
    pub fn field_name(&self) -> &'static str {
        match self.field_model {
            scene::FieldModel::Uniform => "uniform",
            scene::FieldModel::Exact => "exact",
        }
    }
}

/// What a replay ended with.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The world at the end.
    pub end: Sample,
    /// Every snap of every module: (module, time s, snap).
    pub snaps: Vec<(usize, f64, Snap)>,
    /// The bodies along the way (empty where the run keeps none: the
    /// floor, whose units do not move).
    pub track: Track,
    /// Residual of the tilt angle's energy balance, summed over the run, per
    /// module, in units of that module's zero-field barrier energy; `None`
    /// where no balance is kept (quasi-static fidelity, the coupled push).
    pub energy_drift: Option<f64>,
    /// Simulated time (s).
    pub sim_s: f64,
    /// Wall-clock time of the world's steps (s).
    pub wall_s: f64,
    /// CPU time of the world's steps (s).
    pub cpu_s: f64,
    /// World steps taken.
    pub steps: u64,
}

impl Outcome {
    /// The outcome of a run that left `world`, without an energy balance.
    pub fn of(world: &World, sim_s: f64, took: Elapsed, steps: u64) -> Outcome {
        let mut snaps = Vec::new();
        for (m, module) in world.modules.iter().enumerate() {
            snaps.extend(module.snaps.iter().map(|&(t, s)| (m, t, s)));
        }
        snaps.sort_by(|a, b| a.1.total_cmp(&b.1));
        Outcome {
            end: world.sample(),
            snaps,
            track: Track::default(),
            energy_drift: None,
            sim_s,
            wall_s: took.wall_s,
            cpu_s: took.cpu_s,
            steps,
        }
    }
}

/// Steps `scene` at `fidelity` under the field of `log`'s currents from
/// the log's first tick to its last: each step under the currents at its
/// midpoint in time, linear between ticks ([`CoilLog::between`]), as the
/// simulator steps its world. No energy balance is kept (its bookkeeping
/// costs more than the step it checks): [`energy_drift`] is that run again.
pub fn replay(scene: &Scene, log: &CoilLog, fidelity: &Fidelity) -> Result<Outcome, StepError> {
    run(scene, log, fidelity, false)
}

/// The energy balance's residual of [`replay`]'s run (see
/// [`Outcome::energy_drift`]): the same steps again, untimed, with the
/// balance kept over each. `None` where no balance is kept.
pub fn energy_drift(
    scene: &Scene,
    log: &CoilLog,
    fidelity: &Fidelity,
) -> Result<Option<f64>, StepError> {
    Ok(run(scene, log, fidelity, true)?.energy_drift)
}

/// [`replay`], keeping the energy balance if `balance` and the fidelity
/// allows one.
fn run(
    scene: &Scene,
    log: &CoilLog,
    fidelity: &Fidelity,
    balance: bool,
) -> Result<Outcome, StepError> {
    let scene = fidelity.apply(scene);
    if scene.adaptive.is_some() {
        return replay_adaptive(&scene, log);
    }
    let mut world = World::from_scene(&scene).map_err(|_| StepError::InvalidStep(scene.dt_s))?;
    let rig = Rig::default();
    let model = fidelity.field_model.into();
    let dt = fidelity.dt_s;
    let total = log.duration_s();
    let steps = fixed_steps(total, dt);
    let field = FieldOfCurrents::new(&rig, model, log.between());
    let keep_balance =
        balance && fidelity.fidelity == scene::Fidelity::Dynamic && world.cylinder.is_none();
    let mut balance = Balance::new(&world);
    let mut track = Track::new();
    let started = Stopwatch::start();
    for i in 0..steps {
        let h = if i + 1 == steps {
            total - (steps - 1) as f64 * dt
        } else {
            dt
        };
        let before = keep_balance.then(|| Balance::snapshot(&world));
        world.step_in_time(h, &|p, t| field.at(p, t))?;
        if let Some(before) = before {
            balance.add(&world, &before, h);
        }
        track.note(&world);
    }
    let mut outcome = Outcome::of(&world, total, started.elapsed(), steps);
    outcome.energy_drift = keep_balance.then(|| balance.worst());
    outcome.track = track;
    Ok(outcome)
}

/// Steps `scene`, which asks for adaptive stepping, with the
/// error-controlled stepper under the field of `log`'s currents, seen as in
/// [`replay`], from the log's first tick to its last, in one call.
fn replay_adaptive(scene: &Scene, log: &CoilLog) -> Result<Outcome, StepError> {
    let mut world = World::from_scene(scene).map_err(|_| StepError::InvalidStep(scene.dt_s))?;
    let tol = world.adaptive.ok_or(StepError::Unsupported(
        "the scene does not ask for adaptive stepping",
    ))?;
    let rig = Rig::default();
    let model = scene.field_model.into();
    let currents = log.between();
    let per_amp = |p: [f64; 3]| rig.per_amp(p, model);
    let total = log.duration_s();
    let mut track = Track::new();
    let mut stepper = Stepper::default();
    let started = Stopwatch::start();
    // In chunks that end on the track's marks, so that each mark sees the
    // world at its time; the last step of a chunk is cut short there.
    while world.time < total {
        let to = track.next_s().min(total);
        stepper.advance(&mut world, to, &|t| currents.at(t), &per_amp, &tol)?;
        track.note(&world);
    }
    let mut outcome = Outcome::of(&world, total, started.elapsed(), stepper.total().accepted);
    outcome.track = track;
    Ok(outcome)
}

/// The energy balance of each module's tilt angle over a step in which the
/// body-frame field `b` is held: H = E_mech − m_net·b + E_wall changes only
/// by the damping's dissipation, c ∫ω² dt. The integral is taken over the
/// cubic Hermite interpolant of ω (from ω and θa'' at both ends) with
/// 4-point Gauss–Legendre, exact for that interpolant, so the quadrature's
/// own error is of fourth order and the residual measures the integrator.
struct Balance {
    residual: Vec<f64>,
    scale: Vec<f64>,
}

/// A module's tilt state and pose before a step, and the wall as the step
/// found it (its plastic set is held over the step).
struct Before {
    tilt: UnitState,
    pose: Pose,
    wall: Option<crate::robot::world::wall::Wall>,
}

impl Balance {
    fn new(world: &World) -> Balance {
        let scale = world
            .modules
            .iter()
            .map(|m| {
                let barrier = m.unit.barrier().unwrap_or(std::f64::consts::FRAC_PI_4);
                m.unit.energy(barrier).total.abs().max(f64::MIN_POSITIVE)
            })
            .collect();
        Balance {
            residual: vec![0.0; world.modules.len()],
            scale,
        }
    }

    fn snapshot(world: &World) -> Vec<Before> {
        world
            .modules
            .iter()
            .map(|m| Before {
                tilt: m.tilt,
                pose: m.pose,
                wall: world.wall,
            })
            .collect()
    }

    fn add(&mut self, world: &World, before: &[Before], h: f64) {
        for (i, (m, b0)) in world.modules.iter().zip(before).enumerate() {
            let bb = b0.pose.to_body(m.field);
            let b = [bb[0], bb[1]];
            let wall = b0.wall.filter(|w| w.contains(b0.pose.y));
            let lx = m.unit.params.lx_m;
            let wall_energy = |theta: f64| {
                wall.map_or(0.0, |w| {
                    w.energy(crate::robot::world::wall::bulge(lx, theta))
                })
            };
            let q_ext = |theta: f64| wall.map_or(0.0, |w| w.tilt_force(lx, theta));
            let h_of = |s: UnitState| {
                let mn = m.unit.net_moment(s.theta_a);
                mechanical_energy(&m.unit, s) - (mn[0] * b[0] + mn[1] * b[1])
                    + wall_energy(s.theta_a)
            };
            let (s0, s1) = (b0.tilt, m.tilt);
            let a0 = acceleration(&m.unit, s0, b, q_ext(s0.theta_a));
            let a1 = acceleration(&m.unit, s1, b, q_ext(s1.theta_a));
            let dissipated =
                m.unit.params.damping * hermite_square_integral(s0.omega, a0, s1.omega, a1, h);
            self.residual[i] += h_of(s1) - h_of(s0) + dissipated;
        }
    }

    /// The largest |residual| over the modules, relative to the barrier.
    fn worst(&self) -> f64 {
        self.residual
            .iter()
            .zip(&self.scale)
            .map(|(r, s)| (r / s).abs())
            .fold(0.0, f64::max)
    }
}

/// ∫₀ʰ w(t)² dt for the cubic Hermite w with w(0) = `w0`, w'(0) = `a0`,
/// w(h) = `w1`, w'(h) = `a1` (4-point Gauss–Legendre: exact for degree 7).
pub fn hermite_square_integral(w0: f64, a0: f64, w1: f64, a1: f64, h: f64) -> f64 {
    const X: [f64; 4] = [
        -0.861_136_311_594_052_6,
        -0.339_981_043_584_856_3,
        0.339_981_043_584_856_3,
        0.861_136_311_594_052_6,
    ];
    const W: [f64; 4] = [
        0.347_854_845_137_453_9,
        0.652_145_154_862_546_1,
        0.652_145_154_862_546_1,
        0.347_854_845_137_453_9,
    ];
    X.iter()
        .zip(W)
        .map(|(&x, w)| {
            let s = 0.5 * (x + 1.0);
            let (s2, s3) = (s * s, s * s * s);
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            let v = h00 * w0 + h10 * h * a0 + h01 * w1 + h11 * h * a1;
            w * v * v
        })
        .sum::<f64>()
        * 0.5
        * h
}

/// How many fixed steps of `dt` cover `total`: a whole number of them when
/// `total` is one to round-off, else one more, whose last step is shorter.
pub(super) fn fixed_steps(total: f64, dt: f64) -> u64 {
    let ratio = total / dt;
    if (ratio - ratio.round()).abs() < 1e-6 {
        ratio.round() as u64
    } else {
        ratio.ceil() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_integral_is_exact_for_a_cubic() {
        // w(t) = 1 + 2t - 3t² + t³ on [0, 2]: ∫w² computed by expanding.
        let w = |t: f64| 1.0 + 2.0 * t - 3.0 * t * t + t * t * t;
        let dw = |t: f64| 2.0 - 6.0 * t + 3.0 * t * t;
        let h = 2.0;
        let got = hermite_square_integral(w(0.0), dw(0.0), w(h), dw(h), h);
        // Fine composite Simpson as the independent value.
        let n = 20_000;
        let mut s = 0.0;
        for k in 0..=n {
            let t = h * k as f64 / n as f64;
            let c = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += c * w(t) * w(t);
        }
        s *= h / n as f64 / 3.0;
        assert!((got - s).abs() < 1e-9 * s.abs(), "{got} vs {s}");
    }
}
