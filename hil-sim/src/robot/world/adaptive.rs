//! Error-controlled stepping of a crawling world over long intervals.
//!
//! The fixed-step world ([`World::step`]) advances the tilt angle with an
//! integrator and then moves the body once per step from the step's
//! extension change and end-of-step load: a first-order update that needs a
//! short step everywhere, even while nothing moves. Here the tilt angle, the
//! planar position and the heading of a module are one ODE,
//! `y = [θa, ω, x, y, ψ, u]` (`u` the centre's velocity along body Y when the
//! body has in-plane inertia, else unused), advanced by a linearly implicit Rosenbrock pair
//! (Shampine and Reichelt's ode23s: second order, L-stable, with a
//! third-order error estimate) whose step follows its own error estimate:
//! short through a snap or a field edge, long while the field is steady.
//!
//! What it covers: modules on the ground, with or without friction, at
//! dynamic fidelity; no water, wall or cylinder (those scenes keep the
//! fixed-step world). The coils' field is linear in their currents, so the
//! caller gives the currents as a function of time and the field per ampere
//! of each axis as a function of position; the latter is held over a step,
//! and taken again once the body has moved more than the position
//! tolerance (the body moves micrometres in a step).
//! The stiff tilt block of the Jacobian and the heading's own derivative
//! are analytic; the weak couplings between blocks are left out, as a
//! W-method allows. The currents are continuous in time (straight between
//! control ticks, [`crate::coil::between`]), and the formula's term in the
//! time derivative of the right-hand side is taken by the secant over the
//! step: one more evaluation of the right-hand side per step, for an error
//! estimate that sees the field change (without it, the estimate read about
//! half the true local error while the field ramped, and the steps were
//! half as long for the same error, docs/benchmarks/history.md).

use crate::integrate::axpy;
use crate::robot::unit::dynamics::{acceleration_and_jacobian, acceleration_sc};
use crate::robot::unit::energy::Stiffness;
use crate::robot::unit::UnitState;
use crate::scene::Fidelity;

use super::feet::{self, Friction};
use super::pose::Rotation;
use super::{Module, Pose, StepError, World};

/// The coil currents (A per axis) at a time (s).
pub type Currents<'a> = &'a dyn Fn(f64) -> [f64; 3];

/// The field per ampere of each axis (T/A, global frame) at a global
/// position (m).
pub type PerAmp<'a> = &'a dyn Fn([f64; 3]) -> [[f64; 3]; 3];

/// The error-controlled method.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Pair {
    /// Shampine and Reichelt's ode23s: two stages, second order, with a
    /// third-order error estimate; cheap per step, for loose tolerances.
    #[default]
    Ros23,
    /// Rang and Angermann's ROS34PW2: a Rosenbrock–W method of four stages,
    /// third order with an embedded second-order solution, L-stable and
    /// stiffly accurate. A W-method keeps its order with the approximate
    /// Jacobian used here (the weak couplings left out), so it stays third
    /// order on the crawl; for tight tolerances.
    Ros34pw2,
}

impl Pair {
    /// The method's name, as scenes and the bench tables spell it.
    pub fn name(self) -> &'static str {
        match self {
            Pair::Ros23 => "ros23",
            Pair::Ros34pw2 => "ros34pw2",
        }
    }
}

/// Settings of the error control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// The method.
    pub pair: Pair,
    /// Allowed local error per step, relative to each component's scale:
    /// 1 rad for θa and ψ, the facet side for the position, and 1 rad times
    /// the rate at which damping removes ω for ω.
    pub tol: f64,
    /// Longest step (s): a field change shorter than this could otherwise
    /// be stepped over unseen.
    pub max_step_s: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Tolerance {
            pair: Pair::default(),
            tol: 1e-6,
            max_step_s: 1e-2,
        }
    }
}

/// Steps taken and refused, over every module.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: u64,
    /// Steps refused by the error control and retried shorter.
    pub rejected: u64,
}

/// Shortest step before the error control gives up (s).
const MIN_STEP_S: f64 = 1e-12;

/// Why a world cannot be stepped here, if it cannot.
pub fn unsupported(world: &World) -> Option<&'static str> {
    if world.fidelity != Fidelity::Dynamic {
        Some("adaptive stepping needs fidelity `dynamic`")
    } else if world.water.is_some() {
        Some("adaptive stepping does not model water")
    } else if world.wall.is_some() {
        Some("adaptive stepping does not model a wall")
    } else if world.cylinder.is_some() {
        Some("adaptive stepping does not model a cylinder")
    } else {
        None
    }
}

/// Per-module step sizes carried from one call to the next.
#[derive(Debug, Clone, Default)]
pub struct Stepper {
    next: Vec<f64>,
    total: Stats,
}

impl Stepper {
    /// Steps taken and refused over every call so far.
    pub fn total(&self) -> Stats {
        self.total
    }

    /// Advances `world` to `t_end` (s) under the field of `currents` through
    /// `per_amp`.
    pub fn advance(
        &mut self,
        world: &mut World,
        t_end: f64,
        currents: Currents<'_>,
        per_amp: PerAmp<'_>,
        tol: &Tolerance,
    ) -> Result<Stats, StepError> {
        if let Some(why) = unsupported(world) {
            return Err(StepError::Unsupported(why));
        }
        if !(tol.tol.is_finite() && tol.tol > 0.0 && tol.max_step_s > 0.0) {
            return Err(StepError::InvalidStep(tol.max_step_s));
        }
        let t0 = world.time;
        if !(t_end.is_finite() && t_end > t0) {
            return Err(StepError::InvalidStep(t_end - t0));
        }
        self.next
            .resize(world.modules.len(), 1e-4f64.min(tol.max_step_s));
        let mut stats = Stats::default();
        let (friction, drag) = (world.friction, world.rotation_drag);
        let inertia = world.body_inertia && friction.is_some();
        for (i, m) in world.modules.iter_mut().enumerate() {
            let ode = ModuleOde {
                m,
                stiffness: Stiffness::of(&m.unit.params),
                friction,
                drag,
                inertia,
                currents,
            };
            let mut y = ode.state();
            let (mut t, mut h) = (t0, self.next[i]);
            let mut snaps = Vec::new();
            let mut tracker = ode.m.tracker;
            // The field per ampere is taken again once the body has moved
            // more than the position tolerance from where it was last
            // taken: the exact map costs more than the rest of a step.
            let moved = tol.tol * ode.m.unit.params.lx_m;
            let mut units_at = [y[2], y[3]];
            let mut units = per_amp([y[2], y[3], 0.0]);
            // The derivative at (t, y): the last stage of an accepted step
            // is the first of the next (the pair is "first same as last"),
            // and a refused step starts again from the same point.
            let mut f_here = None;
            while t_end - t > 1e-12 * (t_end - t0) {
                // The floor grows with t: below a few ulps of t a step
                // would not change it.
                let floor = MIN_STEP_S.max(8.0 * f64::EPSILON * t.abs());
                let h_try = h.min(tol.max_step_s).min(t_end - t);
                if (y[2] - units_at[0]).hypot(y[3] - units_at[1]) > moved {
                    units_at = [y[2], y[3]];
                    units = per_amp([y[2], y[3], 0.0]);
                    f_here = None;
                }
                let b = mul(&units, currents(t));
                if !b.iter().all(|v| v.is_finite()) {
                    return Err(StepError::NonFiniteField {
                        at: [y[2], y[3], 0.0],
                        b,
                    });
                }
                let f0 = *f_here.get_or_insert_with(|| ode.derivative(t, &y, &units));
                let (y1, err, f1) = ode.w_step(tol.pair, t, &y, f0, h_try, &units);
                if !y1.iter().all(|v| v.is_finite()) {
                    if h_try <= floor {
                        return Err(StepError::NonFinite(i));
                    }
                    h = 0.2 * h_try;
                    stats.rejected += 1;
                    continue;
                }
                let norm = ode.error_norm(&err, tol.tol);
                if norm.is_nan() || norm > 1.0 {
                    if h_try <= floor {
                        return Err(StepError::StepUnderflow { module: i, t });
                    }
                    // A NaN estimate shrinks the step as far as allowed.
                    let shrink = if norm.is_nan() {
                        0.2
                    } else {
                        (0.9 * norm.powf(-1.0 / 3.0)).clamp(0.2, 1.0)
                    };
                    h = h_try * shrink;
                    stats.rejected += 1;
                    continue;
                }
                // A snap: where the step's dense output crosses the level.
                let level = tracker.level();
                if let Some(snap) = tracker.update(y1[0]) {
                    snaps.push((t + h_try * crossing(level, &y, &y1, h_try), snap));
                }
                y = y1;
                t += h_try;
                f_here = Some(f1);
                stats.accepted += 1;
                let grow = if norm > 0.0 {
                    0.9 * norm.powf(-1.0 / 3.0)
                } else {
                    5.0
                };
                // Keep the step the controller wanted, not the one cut
                // short by the end of the interval. It may grow again right
                // after a refusal: holding it there, as is common, left the
                // mean step as it was and moved the L path's final position
                // by 0.04 mm (docs/benchmarks/history.md).
                if h_try == h.min(tol.max_step_s) {
                    h = h_try * grow.clamp(0.2, 5.0);
                }
            }
            self.next[i] = h;
            let field = mul(&per_amp([y[2], y[3], 0.0]), currents(t_end));
            if !field.iter().all(|v| v.is_finite()) {
                return Err(StepError::NonFiniteField {
                    at: [y[2], y[3], 0.0],
                    b: field,
                });
            }
            m.tracker = tracker;
            m.snaps.extend(snaps);
            m.tilt = UnitState {
                theta_a: y[0],
                omega: y[1],
            };
            if !m.pinned {
                m.pose = Pose {
                    x: y[2],
                    y: y[3],
                    psi: y[4],
                };
            }
            m.velocity = if inertia && !m.pinned {
                let g = m.pose.to_global([0.0, y[5], 0.0]);
                [g[0], g[1]]
            } else {
                [0.0; 2]
            };
            m.field = field;
            m.in_water = false;
        }
        world.time = t_end;
        self.total.accepted += stats.accepted;
        self.total.rejected += stats.rejected;
        Ok(stats)
    }
}

/// Where in a step of `h` from `y` to `y1` θa crosses `level`, as a
/// fraction of the step: the root of the cubic Hermite interpolant of θa
/// from its values and rates (θa' = ω, exact at both ends), which is
/// accurate to fourth order in `h` where a straight line between the ends
/// is only second order. The ends lie on either side of the level (the
/// tracker saw the crossing); bisection keeps the root inside.
fn crossing(level: f64, y: &[f64; 6], y1: &[f64; 6], h: f64) -> f64 {
    let (p0, p1, m0, m1) = (y[0] - level, y1[0] - level, h * y[1], h * y1[1]);
    let at = |s: f64| {
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + s) * m0
            + (3.0 * s2 - 2.0 * s3) * p1
            + (s3 - s2) * m1
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    if p0 * p1 > 0.0 || (p0 * p1).is_nan() {
        // Not bracketed (NaN): the straight line's fraction.
        return (-p0 / (p1 - p0)).clamp(0.0, 1.0);
    }
    // 2^-52 of the step: below the rounding of t itself.
    for _ in 0..52 {
        let mid = 0.5 * (lo + hi);
        if (at(mid) <= 0.0) == (p0 <= 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// What both W-methods' stages share in one step of `h` from `(t, y)`.
struct StepFrom<'y> {
    t: f64,
    y: &'y [f64; 6],
    /// The derivative at `(t, y)`.
    f0: [f64; 6],
    h: f64,
    /// f(t + h, y) − f(t, y): h ∂f/∂t by the secant over the step.
    hft: [f64; 6],
    jac: Blocks,
}

/// The diagonal blocks of a W-method's Jacobian kept for a module's ODE
/// ([`ModuleOde::jacobian`]): the tilt block ∂(θa', ω')/∂(θa, ω) with
/// θa' = ω, ∂ψ'/∂ψ and ∂u'/∂u; zero for x and y.
struct Blocks {
    /// ∂ω'/∂θa and ∂ω'/∂ω.
    tilt: [f64; 2],
    psi: f64,
    u: f64,
}

impl Blocks {
    /// J v.
    fn apply(&self, v: &[f64; 6]) -> [f64; 6] {
        [
            v[1],
            self.tilt[0] * v[0] + self.tilt[1] * v[1],
            0.0,
            0.0,
            self.psi * v[4],
            self.u * v[5],
        ]
    }

    /// The solver of (I − g J) k = r, block by block.
    fn inverse(&self, g: f64) -> impl Fn([f64; 6]) -> [f64; 6] {
        let (a, b, c, d) = (1.0, -g, -g * self.tilt[0], 1.0 - g * self.tilt[1]);
        let det = a * d - b * c;
        let (wpsi, wu) = (1.0 - g * self.psi, 1.0 - g * self.u);
        move |r: [f64; 6]| {
            [
                (d * r[0] - b * r[1]) / det,
                (a * r[1] - c * r[0]) / det,
                r[2],
                r[3],
                r[4] / wpsi,
                r[5] / wu,
            ]
        }
    }
}

/// ROS34PW2's coefficients (J. Rang and L. Angermann, BIT Numer. Math. 45,
/// 2005): stage i evaluates f at y + h Σ α_ij k_j and adds
/// h J Σ γ_ij k_j; γ is the diagonal.
mod ros34pw2 {
    pub const GAMMA: f64 = 4.358_665_215_084_59e-1;
    pub const A21: f64 = 8.717_330_430_169_18e-1;
    pub const A31: f64 = 8.445_706_001_536_942e-1;
    pub const A32: f64 = -1.129_906_423_648_418e-1;
    pub const G21: f64 = -8.717_330_430_169_18e-1;
    pub const G31: f64 = -9.033_805_701_304_408e-1;
    pub const G32: f64 = 5.418_067_238_809_533e-2;
    pub const G41: f64 = 2.421_238_070_609_535e-1;
    pub const G42: f64 = -1.223_250_583_904_515;
    pub const G43: f64 = 5.452_602_553_351_021e-1;
    /// The third-order weights.
    pub const B: [f64; 4] = [
        2.421_238_070_609_535e-1,
        -1.223_250_583_904_515,
        1.545_260_255_335_102,
        4.358_665_215_084_59e-1,
    ];
    /// The embedded second-order weights.
    pub const B_HAT: [f64; 4] = [
        3.781_090_314_581_937e-1,
        -9.604_229_221_242_318e-2,
        0.5,
        2.179_332_607_542_295e-1,
    ];
}

/// Σ_a I_a u_a: the field of currents `i` from fields per ampere `u`.
fn mul(u: &[[f64; 3]; 3], i: [f64; 3]) -> [f64; 3] {
    let mut b = [0.0; 3];
    for (ua, ia) in u.iter().zip(i) {
        for k in 0..3 {
            b[k] += ua[k] * ia;
        }
    }
    b
}

/// One module's ODE in `[θa, ω, x, y, ψ, u]`.
struct ModuleOde<'a, 'f> {
    m: &'a Module,
    /// The energy's constants of the module's unit, taken once per call.
    stiffness: Stiffness,
    friction: Option<Friction>,
    drag: f64,
    /// The body has in-plane inertia (and friction): `u` is a state.
    inertia: bool,
    currents: Currents<'f>,
}

/// What the rows' friction and the turn need of the unit at one state,
/// from one sine and cosine of its tilt.
struct Rows {
    /// The net moment (A m², body frame).
    moment: [f64; 2],
    /// The rows' spacing along body Y (m).
    spacing: f64,
    /// The torque about body X that lifts the front row (N m).
    lift: f64,
    /// The extension's rate d(2 Lx sin θa)/dt (m/s).
    extension_rate: f64,
}

impl Rows {
    /// At a tilt with sine and cosine `(sin, cos)`, opening at `omega`
    /// (rad/s), under the body field `b`.
    fn of(m: &Module, (sin, cos): (f64, f64), omega: f64, b: [f64; 3]) -> Rows {
        let moment = m.unit.net_moment_sc((sin, cos));
        Rows {
            moment,
            spacing: m.unit.row_spacing_of_sin(sin),
            lift: moment[1] * b[2],
            extension_rate: 2.0 * m.unit.params.lx_m * cos * omega,
        }
    }
}

impl ModuleOde<'_, '_> {
    fn state(&self) -> [f64; 6] {
        let m = self.m;
        let u = if self.inertia {
            m.pose.to_body([m.velocity[0], m.velocity[1], 0.0])[1]
        } else {
            0.0
        };
        [
            m.tilt.theta_a,
            m.tilt.omega,
            m.pose.x,
            m.pose.y,
            m.pose.psi,
            u,
        ]
    }

    /// Body-frame field at time `t` for the heading's rotation `turn`.
    fn body_field(&self, t: f64, turn: Rotation, units: &[[f64; 3]; 3]) -> [f64; 3] {
        turn.to_body(mul(units, (self.currents)(t)))
    }

    /// The Coulomb torque holding the heading (N m) on the ground with the
    /// rows `spacing` (m) apart.
    fn hold(&self, spacing: f64) -> f64 {
        self.friction.map_or(0.0, |fr| {
            fr.mu * self.m.weight() * self.m.turning_lever_of_spacing(spacing)
        })
    }

    /// ψ' (rad/s) with the rows `spacing` (m) apart for net moment `mn`
    /// under body field `b`, and its derivative with respect to ψ (the body
    /// field turns with −ψ).
    fn yaw_rate(&self, spacing: f64, mn: [f64; 2], b: [f64; 3]) -> (f64, f64) {
        let tau = mn[0] * b[1] - mn[1] * b[0];
        let net = tau.abs() - self.hold(spacing);
        if net > 0.0 {
            let dtau = -mn[0] * b[0] - mn[1] * b[1];
            (tau.signum() * net / self.drag, dtau / self.drag)
        } else {
            (0.0, 0.0)
        }
    }

    fn derivative(&self, t: f64, y: &[f64; 6], units: &[[f64; 3]; 3]) -> [f64; 6] {
        self.rates(t, y, units, None)
    }

    /// The derivative at `(t, y)` where it is `f` at an earlier time, for
    /// the step's time-derivative term: the tilt and the heading taken
    /// again, the position's rates kept (they change with time only through
    /// the rows' loads, and their friction solve is most of the cost of a
    /// derivative).
    fn derivative_later(
        &self,
        t: f64,
        y: &[f64; 6],
        units: &[[f64; 3]; 3],
        f: &[f64; 6],
    ) -> [f64; 6] {
        if self.inertia {
            // The position's rates are the state's own velocity: nothing
            // to save.
            return self.rates(t, y, units, None);
        }
        self.rates(t, y, units, Some([f[2], f[3]]))
    }

    /// The derivative at `(t, y)`, with the position's rates `kept` if
    /// given, else from the feet's friction balance.
    fn rates(
        &self,
        t: f64,
        y: &[f64; 6],
        units: &[[f64; 3]; 3],
        kept: Option<[f64; 2]>,
    ) -> [f64; 6] {
        let m = self.m;
        // Each angle's sine and cosine, taken once for every term below.
        let turn = Rotation::of(y[4]);
        let b = self.body_field(t, turn, units);
        let s = UnitState {
            theta_a: y[0],
            omega: y[1],
        };
        if !b.iter().chain(y).all(|v| v.is_finite()) {
            // Refused by the caller's finiteness check; the friction solve
            // is not given NaN.
            return [f64::NAN; 6];
        }
        let tilt = y[0].sin_cos();
        let acc = acceleration_sc(&m.unit, &self.stiffness, s, tilt, [b[0], b[1]], 0.0);
        if m.pinned {
            return [y[1], acc, 0.0, 0.0, 0.0, 0.0];
        }
        let rows = Rows::of(m, tilt, y[1], b);
        let yaw = self.yaw_rate(rows.spacing, rows.moment, b).0;
        if self.inertia {
            let (force, _) = self.friction_force(&rows, y[5]);
            let g = turn.to_global([0.0, y[5], 0.0]);
            return [y[1], acc, g[0], g[1], yaw, force / m.mass];
        }
        let [vx, vy] = kept.unwrap_or_else(|| self.centre_velocity(&rows, turn));
        [y[1], acc, vx, vy, yaw, 0.0]
    }

    /// The rows' friction force along body Y (N) on a body whose centre
    /// moves at `u` (m/s), and its derivative with respect to it (zero
    /// without friction).
    fn friction_force(&self, rows: &Rows, u: f64) -> (f64, f64) {
        let Some(fr) = self.friction else {
            return (0.0, 0.0);
        };
        let load = feet::support(self.m.weight(), rows.lift, rows.spacing);
        feet::friction_force(&fr, load, rows.extension_rate, u)
    }

    /// The centre's velocity (m/s, global) from the feet's friction balance
    /// (zero without friction), the heading's rotation `turn`.
    fn centre_velocity(&self, rows: &Rows, turn: Rotation) -> [f64; 2] {
        let Some(fr) = self.friction else {
            return [0.0; 2];
        };
        let load = feet::support(self.m.weight(), rows.lift, rows.spacing);
        let (vf, vr) = feet::row_velocities(&fr, load, rows.extension_rate, 0.0, None);
        let g = turn.to_global([0.0, 0.5 * (vf + vr), 0.0]);
        [g[0], g[1]]
    }

    /// The blocks of the Jacobian kept ([`Blocks`]).
    fn jacobian(&self, t: f64, y: &[f64; 6], units: &[[f64; 3]; 3]) -> Blocks {
        let b = self.body_field(t, Rotation::of(y[4]), units);
        let s = UnitState {
            theta_a: y[0],
            omega: y[1],
        };
        // With the energy's constants taken once for the call, as the
        // derivative takes them.
        let (_, tilt) =
            acceleration_and_jacobian(&self.m.unit, &self.stiffness, s, [b[0], b[1]], 0.0);
        if self.m.pinned {
            return Blocks {
                tilt,
                psi: 0.0,
                u: 0.0,
            };
        }
        let rows = Rows::of(self.m, y[0].sin_cos(), y[1], b);
        let psi = self.yaw_rate(rows.spacing, rows.moment, b).1;
        let u = if self.inertia {
            self.friction_force(&rows, y[5]).1 / self.m.mass
        } else {
            0.0
        };
        Blocks { tilt, psi, u }
    }

    /// One step of `pair` of `h` from `(t, y)`, where the derivative is
    /// `f0`: the new state, the error estimate and the derivative at the
    /// new state.
    fn w_step(
        &self,
        pair: Pair,
        t: f64,
        y: &[f64; 6],
        f0: [f64; 6],
        h: f64,
        units: &[[f64; 3]; 3],
    ) -> ([f64; 6], [f64; 6], [f64; 6]) {
        // The time derivative of the right-hand side (the currents change
        // along their straight lines), by the secant over the step.
        let ft = self.derivative_later(t + h, y, units, &f0);
        let mut hft = [0.0; 6];
        for i in 0..6 {
            hft[i] = ft[i] - f0[i];
        }
        let from = StepFrom {
            t,
            y,
            f0,
            h,
            hft,
            jac: self.jacobian(t, y, units),
        };
        match pair {
            Pair::Ros23 => self.ros23(&from, units),
            Pair::Ros34pw2 => self.ros34pw2(&from, units),
        }
    }

    /// One ode23s step ([`Self::w_step`]).
    fn ros23(&self, from: &StepFrom<'_>, units: &[[f64; 3]; 3]) -> ([f64; 6], [f64; 6], [f64; 6]) {
        let StepFrom {
            t, y, f0, h, hft, ..
        } = *from;
        let d = 1.0 / (2.0 + std::f64::consts::SQRT_2);
        let e32 = 6.0 + std::f64::consts::SQRT_2;
        // W = I − h d J, block diagonal: the tilt block, ψ, u, and identity
        // for x and y.
        let solve = from.jac.inverse(h * d);
        let mut hdt = [0.0; 6];
        for i in 0..6 {
            hdt[i] = d * hft[i];
        }
        let mut r0 = [0.0; 6];
        for i in 0..6 {
            r0[i] = f0[i] + hdt[i];
        }
        let k1 = solve(r0);
        let y_half = axpy(y, &k1, 0.5 * h);
        let f1 = self.derivative(t + 0.5 * h, &y_half, units);
        let mut r = [0.0; 6];
        for i in 0..6 {
            r[i] = f1[i] - k1[i];
        }
        let s = solve(r);
        let mut k2 = [0.0; 6];
        for i in 0..6 {
            k2[i] = s[i] + k1[i];
        }
        let y1 = axpy(y, &k2, h);
        let f2 = self.derivative(t + h, &y1, units);
        for i in 0..6 {
            r[i] = f2[i] - e32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i]) + hdt[i];
        }
        let k3 = solve(r);
        let mut err = [0.0; 6];
        for i in 0..6 {
            err[i] = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i]);
        }
        (y1, err, f2)
    }

    /// One ROS34PW2 step ([`Self::w_step`]); the error estimate is the
    /// third- less the second-order solution. The time derivative of the
    /// right-hand side is the secant over the step; a W-method keeps its
    /// order with it.
    fn ros34pw2(
        &self,
        from: &StepFrom<'_>,
        units: &[[f64; 3]; 3],
    ) -> ([f64; 6], [f64; 6], [f64; 6]) {
        use ros34pw2::*;
        let StepFrom {
            t, y, f0, h, hft, ..
        } = *from;
        let jac = &from.jac;
        let solve = jac.inverse(h * GAMMA);
        // The stages' time weights γ_i = Σ_j γ_ij (γ_4 = 0).
        let (g2, g3) = (GAMMA + G21, GAMMA + G31 + G32);
        // One stage: W k = f(t + c h, y + h Σ α k) + h J Σ γ k + γ_i h f_t.
        let stage = |c: f64, alpha: [f64; 6], gamma: [f64; 6], gi: f64| {
            let f = self.derivative(t + c * h, &axpy(y, &alpha, h), units);
            let jg = jac.apply(&gamma);
            let mut r = [0.0; 6];
            for i in 0..6 {
                r[i] = f[i] + h * jg[i] + gi * hft[i];
            }
            solve(r)
        };
        let mut r = [0.0; 6];
        for i in 0..6 {
            r[i] = f0[i] + GAMMA * hft[i];
        }
        let k1 = solve(r);
        let k2 = stage(A21, k1.map(|v| A21 * v), k1.map(|v| G21 * v), g2);
        let mut a3 = [0.0; 6];
        let mut c3 = [0.0; 6];
        for i in 0..6 {
            a3[i] = A31 * k1[i] + A32 * k2[i];
            c3[i] = G31 * k1[i] + G32 * k2[i];
        }
        let k3 = stage(A31 + A32, a3, c3, g3);
        let mut c4 = [0.0; 6];
        for i in 0..6 {
            c4[i] = G41 * k1[i] + G42 * k2[i] + G43 * k3[i];
        }
        let k4 = stage(1.0, k3, c4, 0.0);
        let (mut y1, mut err) = (*y, [0.0; 6]);
        for i in 0..6 {
            let k = [k1[i], k2[i], k3[i], k4[i]];
            let (mut high, mut low) = (0.0, 0.0);
            for j in 0..4 {
                high += B[j] * k[j];
                low += B_HAT[j] * k[j];
            }
            y1[i] += h * high;
            err[i] = h * (high - low);
        }
        let f1 = self.derivative(t + h, &y1, units);
        (y1, err, f1)
    }

    /// The largest component of `err` over its allowed size (NaN if any
    /// component is NaN).
    fn error_norm(&self, err: &[f64; 6], tol: f64) -> f64 {
        let p = &self.m.unit.params;
        // ω on the scale of the damping over the facets' spin alone (the
        // scale the tolerances were set on before the rows entered the tilt
        // inertia, which would make it seven times tighter), u on the scale
        // of the rows' speed when the unit opens at ω's scale: the facet
        // side times that rate.
        let rate = p.damping / p.inertia;
        let scale = [1.0, rate, p.lx_m, p.lx_m, 1.0, p.lx_m * rate];
        err.iter()
            .zip(scale)
            .map(|(e, s)| e.abs() / (tol * s))
            .fold(
                0.0,
                |worst, r| if r.is_nan() || r > worst { r } else { worst },
            )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    /// A YS module on the ground with friction, at the workspace centre.
    fn crawler(extra: &str) -> World {
        let text = format!(
            "name = \"t\"\nmodels = [\"robot\", \"friction\"]\nadaptive = {{ tol = 1e-6 }}\n{extra}\n[[robot]]\npreset = \"ys\"\n"
        );
        World::from_scene(&Scene::from_toml(&text).unwrap()).unwrap()
    }

    /// One millitesla per ampere on each axis, everywhere.
    fn per_amp(_p: [f64; 3]) -> [[f64; 3]; 3] {
        [[1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]]
    }

    /// The crawl gait of the study in "amperes" = mT: By and Bz square
    /// waves of 10 mT at 2 Hz in antiphase, edges smoothed over 20 ms as
    /// the firmware's slew limit does.
    fn crawl(t: f64) -> [f64; 3] {
        let s = square(t, 0.0);
        [0.0, s, -s]
    }

    fn advance(world: &mut World, t_end: f64, currents: Currents<'_>, tol: f64) -> Stats {
        advance_by(Pair::Ros23, world, t_end, currents, tol)
    }

    fn advance_by(
        pair: Pair,
        world: &mut World,
        t_end: f64,
        currents: Currents<'_>,
        tol: f64,
    ) -> Stats {
        let tol = Tolerance {
            pair,
            tol,
            ..Tolerance::default()
        };
        Stepper::default()
            .advance(world, t_end, currents, &per_amp, &tol)
            .unwrap()
    }

    #[test]
    fn at_rest_without_a_field_nothing_moves_and_the_steps_grow() {
        let mut w = crawler("");
        let before = (w.modules[0].pose, w.modules[0].tilt);
        let stats = advance(&mut w, 2.0, &|_| [0.0; 3], 1e-6);
        assert_eq!((w.modules[0].pose, w.modules[0].tilt), before);
        assert_eq!(w.time, 2.0);
        // The longest step is 10 ms: 200 of them, plus the growth from the
        // first 0.1 ms step.
        assert!(stats.accepted <= 210, "{stats:?}");
    }

    #[test]
    fn a_crawl_converges_as_the_tolerance_shrinks() {
        let y_at = |tol: f64| {
            let mut w = crawler("");
            advance(&mut w, 2.0, &crawl, tol);
            w.modules[0].pose.y
        };
        let fine = y_at(1e-8);
        let (coarse, mid) = ((y_at(1e-5) - fine).abs(), (y_at(1e-7) - fine).abs());
        assert!(fine.abs() > 1e-3, "the gait crawls: {fine} m");
        assert!(mid < coarse, "{mid} m off at 1e-7, {coarse} m at 1e-5");
    }

    #[test]
    fn a_crawl_agrees_with_the_fixed_step_world_at_a_fine_step() {
        for pair in [Pair::Ros23, Pair::Ros34pw2] {
            a_crawl_agrees_with_the_fixed_step_world(pair);
        }
    }

    fn a_crawl_agrees_with_the_fixed_step_world(pair: Pair) {
        let mut adaptive = crawler("");
        advance_by(pair, &mut adaptive, 2.0, &crawl, 1e-7);
        let dt = 5e-6;
        let mut fixed = crawler(&format!("integrator = {{ method = \"rk4\" }}\ndt_s = {dt}"));
        fixed.adaptive = None;
        while fixed.time < 2.0 - 1e-9 {
            // The field at the middle of each step.
            let i = crawl(fixed.time + 0.5 * dt);
            let field = [1e-3 * i[0], 1e-3 * i[1], 1e-3 * i[2]];
            fixed.step(dt, &|_| field).unwrap();
        }
        let (a, f) = (adaptive.modules[0].pose, fixed.modules[0].pose);
        let moved = f.x.hypot(f.y);
        let apart = (a.x - f.x).hypot(a.y - f.y);
        // Two discretisations of one model: the fixed step converges only
        // to first order where the unit leaves its end stop, so they differ
        // by a fraction of a per cent of the distance crawled.
        assert!(moved > 1e-3, "{pair:?}: the gait crawls: {moved} m");
        assert!(
            apart < 0.01 * moved,
            "{pair:?}: {apart} m apart after {moved} m"
        );
        assert_eq!((a.psi, f.psi), (0.0, 0.0));
    }

    /// One module's ODE stepped by `pair` with the fixed step `h` to `t_end`
    /// under `currents`: the tilt state at the end.
    fn fixed_steps_of(
        pair: Pair,
        world: &World,
        currents: Currents<'_>,
        t_end: f64,
        h: f64,
    ) -> [f64; 2] {
        let m = &world.modules[0];
        let ode = ModuleOde {
            m,
            stiffness: Stiffness::of(&m.unit.params),
            friction: world.friction,
            drag: world.rotation_drag,
            inertia: false,
            currents,
        };
        let units = per_amp([0.0; 3]);
        let mut y = ode.state();
        let mut f = ode.derivative(0.0, &y, &units);
        let n = (t_end / h).round() as usize;
        for i in 0..n {
            let t = i as f64 * h;
            let step = ode.w_step(pair, t, &y, f, h, &units);
            (y, f) = (step.0, step.2);
        }
        [y[0], y[1]]
    }

    #[test]
    fn each_pair_converges_at_its_order_with_a_fixed_step() {
        // A free unit (no ground) opening and closing between 4 and 12 mT
        // of By, smoothly, never snapping nor reaching an end stop: the error of a fixed step against a step
        // eight times finer falls by 2^order per halving.
        let w = World::from_scene(
            &Scene::from_toml("name = \"o\"\nmodels = [\"robot\"]\n[[robot]]\npreset = \"ys\"\n")
                .unwrap(),
        )
        .unwrap();
        let field = |t: f64| {
            [
                0.0,
                8.0 + 4.0 * (std::f64::consts::TAU * 5.0 * t).sin(),
                0.0,
            ]
        };
        for (pair, order) in [(Pair::Ros23, 2.0), (Pair::Ros34pw2, 3.0)] {
            let (t_end, h) = (0.2, 5e-4);
            let fine = fixed_steps_of(pair, &w, &field, t_end, h / 32.0);
            let err = |h: f64| {
                let y = fixed_steps_of(pair, &w, &field, t_end, h);
                (y[0] - fine[0]).abs()
            };
            let (coarse, half) = (err(h), err(h / 2.0));
            let seen = (coarse / half).log2();
            assert!(
                (seen - order).abs() < 0.4,
                "{pair:?}: order {seen:.2} (errors {coarse:e}, {half:e} rad)"
            );
        }
    }

    #[test]
    fn the_dense_output_finds_a_cubic_crossing_exactly() {
        // θa(t) = (t − 0.7)³ + 0.1 (t − 0.7) over a step of 2 s crosses 0
        // at 0.7 s: a fraction 0.35 of the step, which the cubic Hermite
        // interpolant holds exactly and a straight line misses.
        let theta = |t: f64| (t - 0.7f64).powi(3) + 0.1 * (t - 0.7);
        let rate = |t: f64| 3.0 * (t - 0.7f64).powi(2) + 0.1;
        let y = [theta(0.0), rate(0.0), 0.0, 0.0, 0.0, 0.0];
        let y1 = [theta(2.0), rate(2.0), 0.0, 0.0, 0.0, 0.0];
        let s = crossing(0.0, &y, &y1, 2.0);
        assert!((s - 0.35).abs() < 1e-12, "{s}");
        let line = -y[0] / (y1[0] - y[0]);
        assert!((line - 0.35).abs() > 0.05, "{line}");
    }

    #[test]
    fn the_third_order_pair_times_a_snap_under_a_ramp_as_a_fine_fixed_step_does() {
        // +By ramping at 40 mT/s (the study's 0 -> 30 mT in 0.75 s) opens
        // the YS unit near 15 mT.
        let ramp = |t: f64| [0.0, 40.0 * t, 0.0];
        let dt = 1e-5;
        let mut fixed = crawler(&format!("integrator = {{ method = \"rk4\" }}\ndt_s = {dt}"));
        fixed.adaptive = None;
        while fixed.time < 0.6 - 1e-9 {
            let t = fixed.time;
            fixed
                .step_in_time(dt, &|_p, t| {
                    let i = ramp(t);
                    [1e-3 * i[0], 1e-3 * i[1], 1e-3 * i[2]]
                })
                .unwrap();
            assert!(fixed.time > t);
        }
        let want = fixed.modules[0].snaps[0].0;
        assert!(want > 0.3 && want < 0.5, "{want}");
        let snap_at = |tol: f64| {
            let mut w = crawler("");
            advance_by(Pair::Ros34pw2, &mut w, 0.6, &ramp, tol);
            assert_eq!(w.modules[0].snaps.len(), 1);
            w.modules[0].snaps[0].0
        };
        let (loose, tight) = ((snap_at(1e-6) - want).abs(), (snap_at(1e-9) - want).abs());
        assert!(loose < 1e-6, "tol 1e-6: {loose:e} s off");
        assert!(tight < 1e-8, "tol 1e-9: {tight:e} s off");
    }

    /// A square wave of ±10 "amperes" at 2 Hz, `shift` periods early,
    /// edges smoothed over 20 ms as the firmware's slew limit does.
    fn square(t: f64, shift: f64) -> f64 {
        let phase = (2.0 * t + shift).rem_euclid(1.0);
        let edge = |x: f64| (x / 0.02).clamp(0.0, 1.0);
        let s = if phase < 0.5 {
            -1.0 + 2.0 * edge(phase)
        } else {
            1.0 - 2.0 * edge(phase - 0.5)
        };
        10.0 * s
    }

    #[test]
    fn a_crawl_with_the_bodys_inertia_agrees_with_the_fixed_step_world() {
        // The quarter-period gait (Bz a quarter period early), which crawls
        // through slew-limited edges with the body's inertia.
        let gait = |t: f64| [0.0, square(t, 0.0), square(t, 0.25)];
        let inertia = "[friction]\ninertia = true";
        let mut adaptive = crawler(inertia);
        advance(&mut adaptive, 2.0, &gait, 1e-7);
        let dt = 5e-6;
        let mut fixed = crawler(&format!(
            "integrator = {{ method = \"rk4\" }}\ndt_s = {dt}\n{inertia}"
        ));
        fixed.adaptive = None;
        while fixed.time < 2.0 - 1e-9 {
            let i = gait(fixed.time + 0.5 * dt);
            let field = [1e-3 * i[0], 1e-3 * i[1], 1e-3 * i[2]];
            fixed.step(dt, &|_| field).unwrap();
        }
        let (a, f) = (adaptive.modules[0].pose, fixed.modules[0].pose);
        let moved = f.x.hypot(f.y);
        let apart = (a.x - f.x).hypot(a.y - f.y);
        assert!(moved > 1e-3, "the gait crawls: {moved} m");
        assert!(apart < 0.01 * moved, "{apart} m apart after {moved} m");
        // The body's velocity is carried out of the stepper as the fixed
        // step carries it.
        let (va, vf) = (adaptive.modules[0].velocity, fixed.modules[0].velocity);
        assert!(
            (va[1] - vf[1]).abs() < 1e-3 + 0.05 * vf[1].abs(),
            "{va:?} {vf:?}"
        );
    }

    #[test]
    fn a_snap_is_located_and_recorded() {
        let mut w = crawler("");
        // +By 24 mT from t = 0.1 s opens the YS unit.
        let step = |t: f64| if t < 0.1 { [0.0; 3] } else { [0.0, 24.0, 0.0] };
        advance(&mut w, 0.5, &step, 1e-6);
        let snaps = &w.modules[0].snaps;
        assert_eq!(snaps.len(), 1, "{snaps:?}");
        assert!(snaps[0].0 > 0.1 && snaps[0].0 < 0.15, "{snaps:?}");
        assert_eq!(w.modules[0].phase(), crate::robot::unit::Phase::Open);
    }

    #[test]
    fn what_it_does_not_cover_is_refused_and_bad_input_is_named() {
        let text = "name = \"w\"\nmodels = [\"robot\", \"water\"]\n[[robot]]\n";
        let mut w = World::from_scene(&Scene::from_toml(text).unwrap()).unwrap();
        let r =
            Stepper::default().advance(&mut w, 1.0, &|_| [0.0; 3], &per_amp, &Tolerance::default());
        assert!(matches!(r, Err(StepError::Unsupported(_))), "{r:?}");
        let mut w = crawler("");
        let nan = |_t: f64| [f64::NAN, 0.0, 0.0];
        let r = Stepper::default().advance(&mut w, 1.0, &nan, &per_amp, &Tolerance::default());
        assert!(matches!(r, Err(StepError::NonFiniteField { .. })), "{r:?}");
        let r = Stepper::default().advance(
            &mut w,
            -1.0,
            &|_| [0.0; 3],
            &per_amp,
            &Tolerance::default(),
        );
        assert!(matches!(r, Err(StepError::InvalidStep(_))), "{r:?}");
    }
}
