//! Internal dynamics of one unit:
//!
//! ```text
//! I(θa) θa'' = −dU/dθa + T_stop(θa) − c θa' + Q(θa, B) + Q_ext
//!              + m Lx² cos θa sin θa θa'²
//! ```
//!
//! with I(θa) = I_f + m Lx² cos² θa the generalised inertia (the facets'
//! spin and the rows moving apart at ±Lx cos θa θa', Lagrange's equation of
//! `½ I(θa) θa'²` giving the last term), c the damping, Q the generalised force of
//! the body-frame field and Q_ext any generalised force the world adds
//! (a wall pressing on the unit, friction). T_stop is a stiff one-sided
//! spring at θa = 0 (the closed facets touch) and at θa = 90° (the end of
//! the model's range): the energy model does not hold beyond them.
//!
//! State \[0\] and State \[1\] are told apart by [`PhaseTracker`]: the unit is
//! [`Phase::Open`] once θa passes the zero-field barrier by a hysteresis
//! band and [`Phase::Closed`] once it falls back below it by the same band,
//! so a unit that wobbles on the barrier does not report a stream of snaps.
//! The crossing is found by [`crate::integrate::advance`] as an event.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use super::energy::Stiffness;
use super::{magnet, Unit};
use crate::integrate::{advance, Error, Method, System};

/// The tilt angle and its rate.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct UnitState {
    /// Tilt angle θa (rad).
    pub theta_a: f64,
    /// Rate dθa/dt (rad/s).
    pub omega: f64,
}

impl UnitState {
    /// At rest at tilt `theta_a`.
    pub fn at_rest(theta_a: f64) -> Self {
        UnitState {
            theta_a,
            omega: 0.0,
        }
    }

    /// As the integrators' state vector `[θa, ω]`.
    pub fn to_array(self) -> [f64; 2] {
        [self.theta_a, self.omega]
    }

    /// From the integrators' state vector `[θa, ω]`.
    pub fn from_array(x: [f64; 2]) -> Self {
        UnitState {
            theta_a: x[0],
            omega: x[1],
        }
    }
}

/// Torque of the end stops on θa (N m): zero inside [0, 90°].
pub fn stop_torque(unit: &Unit, theta_a: f64) -> f64 {
    let k = unit.params.contact_stiffness;
    if theta_a < 0.0 {
        -k * theta_a
    } else if theta_a > FRAC_PI_2 {
        -k * (theta_a - FRAC_PI_2)
    } else {
        0.0
    }
}

/// Elastic energy stored in the end stops (J).
pub fn stop_energy(unit: &Unit, theta_a: f64) -> f64 {
    let k = unit.params.contact_stiffness;
    let over = if theta_a < 0.0 {
        theta_a
    } else if theta_a > FRAC_PI_2 {
        theta_a - FRAC_PI_2
    } else {
        0.0
    };
    0.5 * k * over * over
}

/// θa'' (rad/s²) under body-frame field `b_body_t` (T) and extra generalised
/// force `q_ext` (N m).
pub fn acceleration(unit: &Unit, s: UnitState, b_body_t: [f64; 2], q_ext: f64) -> f64 {
    acceleration_with(unit, &Stiffness::of(&unit.params), s, b_body_t, q_ext)
}

/// [`acceleration`] with the energy's constants `k` of `unit` taken
/// already.
pub fn acceleration_with(
    unit: &Unit,
    k: &Stiffness,
    s: UnitState,
    b_body_t: [f64; 2],
    q_ext: f64,
) -> f64 {
    // One sine and cosine of θa serve the energy and the magnetic force.
    acceleration_sc(unit, k, s, s.theta_a.sin_cos(), b_body_t, q_ext)
}

/// [`acceleration_with`] from the sine and cosine of θa, `(sn, cs)`, for a
/// caller that needs them for more than the acceleration.
pub fn acceleration_sc(
    unit: &Unit,
    k: &Stiffness,
    s: UnitState,
    (sn, cs): (f64, f64),
    b_body_t: [f64; 2],
    q_ext: f64,
) -> f64 {
    let p = &unit.params;
    acceleration_of(
        unit,
        s,
        k.denergy(s.theta_a, sn, cs),
        magnet::generalised_force_sc(&unit.magnetisation, p.disk_moment(), sn, cs, b_body_t),
        q_ext,
        (sn, cs),
    )
}

/// The generalised force on θa (N m), the centripetal term of the rows
/// included, from the energy's slope `du` and the magnetic force `q`.
fn force_of(unit: &Unit, s: UnitState, du: f64, q: f64, q_ext: f64, (sn, cs): (f64, f64)) -> f64 {
    let p = &unit.params;
    -du + stop_torque(unit, s.theta_a) - p.damping * s.omega
        + q
        + q_ext
        + p.row_term() * cs * sn * s.omega * s.omega
}

/// θa'' from the energy's slope `du` and the magnetic force `q` at θa, whose
/// sine and cosine are `sc`.
fn acceleration_of(unit: &Unit, s: UnitState, du: f64, q: f64, q_ext: f64, sc: (f64, f64)) -> f64 {
    force_of(unit, s, du, q, q_ext, sc) / unit.params.tilt_inertia(sc.1)
}

/// [`acceleration`] and [`acceleration_jacobian`] at once (`k` the energy's
/// constants of `unit`), sharing their trigonometry: the same values as the
/// two calls.
pub fn acceleration_and_jacobian(
    unit: &Unit,
    k: &Stiffness,
    s: UnitState,
    b_body_t: [f64; 2],
    q_ext: f64,
) -> (f64, [f64; 2]) {
    let (sn, cs) = s.theta_a.sin_cos();
    let p = &unit.params;
    let (du, d2u) = k.denergy_pair(s.theta_a, sn, cs);
    let mag = &unit.magnetisation;
    let q = magnet::generalised_force_sc(mag, p.disk_moment(), sn, cs, b_body_t);
    let n = magnet::net_moment_sc(mag, p.disk_moment(), sn, cs);
    let dq = -(n[0] * b_body_t[0] + n[1] * b_body_t[1]);
    let f = force_of(unit, s, du, q, q_ext, (sn, cs));
    (
        f / p.tilt_inertia(cs),
        jacobian_of(unit, s, d2u, dq, f, (sn, cs)),
    )
}

/// The time derivative of the state: (θa', θa'').
pub fn derivative(unit: &Unit, s: UnitState, b_body_t: [f64; 2], q_ext: f64) -> UnitState {
    UnitState {
        theta_a: s.omega,
        omega: acceleration(unit, s, b_body_t, q_ext),
    }
}

/// ∂θa''/∂θa and ∂θa''/∂ω, analytic, for implicit integrators and for the
/// world's own Jacobians.
pub fn acceleration_jacobian(unit: &Unit, s: UnitState, b_body_t: [f64; 2]) -> [f64; 2] {
    acceleration_and_jacobian(unit, &Stiffness::of(&unit.params), s, b_body_t, 0.0).1
}

/// The Jacobian row from the energy's curvature `d2u`, dQ/dθa `dq` and the
/// generalised force `f` at θa, whose sine and cosine are `(sn, cs)`.
fn jacobian_of(
    unit: &Unit,
    s: UnitState,
    d2u: f64,
    dq: f64,
    f: f64,
    (sn, cs): (f64, f64),
) -> [f64; 2] {
    let p = &unit.params;
    let stop = if (0.0..=FRAC_PI_2).contains(&s.theta_a) {
        0.0
    } else {
        p.contact_stiffness
    };
    let rows = p.row_term();
    let w2 = s.omega * s.omega;
    // d(cos θ sin θ)/dθ = cos 2θ; dI/dθ = −2 m Lx² cos θ sin θ.
    let k = -d2u - stop + dq + rows * (cs * cs - sn * sn) * w2;
    let inertia = p.tilt_inertia(cs);
    let di = -2.0 * rows * cs * sn;
    [
        (k - f * di / inertia) / inertia,
        (-p.damping + 2.0 * rows * cs * sn * s.omega) / inertia,
    ]
}

/// Mechanical energy: U_total + stop energy + kinetic energy (J). Without a
/// field and external force it can only decrease (damping).
pub fn mechanical_energy(unit: &Unit, s: UnitState) -> f64 {
    unit.energy(s.theta_a).total
        + stop_energy(unit, s.theta_a)
        + 0.5 * unit.params.tilt_inertia(s.theta_a.cos()) * s.omega * s.omega
}

/// The unit alone as an ODE in `[θa, ω]`, under a body-frame field given as
/// a function of time and a constant extra generalised force.
pub struct UnitOde<'a, F: Fn(f64) -> [f64; 2]> {
    /// The unit.
    pub unit: &'a Unit,
    /// Body-frame in-plane field (T) at time t (s).
    pub field: F,
    /// Extra generalised force on θa (N m).
    pub q_ext: f64,
}

impl<F: Fn(f64) -> [f64; 2]> System<2> for UnitOde<'_, F> {
    fn derivative(&self, t: f64, x: &[f64; 2]) -> [f64; 2] {
        derivative(
            self.unit,
            UnitState::from_array(*x),
            (self.field)(t),
            self.q_ext,
        )
        .to_array()
    }

    fn jacobian(&self, t: f64, x: &[f64; 2]) -> [[f64; 2]; 2] {
        [
            [0.0, 1.0],
            acceleration_jacobian(self.unit, UnitState::from_array(*x), (self.field)(t)),
        ]
    }

    fn derivative_and_jacobian(&self, t: f64, x: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
        let s = UnitState::from_array(*x);
        let k = Stiffness::of(&self.unit.params);
        let (acc, row) = acceleration_and_jacobian(self.unit, &k, s, (self.field)(t), self.q_ext);
        ([s.omega, acc], [[0.0, 1.0], row])
    }
}

/// Which stable state the unit is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// State \[0\]: facets closed, no net moment, soft.
    Closed,
    /// State \[1\]: facets open, net moment nearly 4m, stiff.
    Open,
}

impl Phase {
    /// The study's label: 0 for State \[0\], 1 for State \[1\].
    pub fn digit(self) -> u8 {
        match self {
            Phase::Closed => 0,
            Phase::Open => 1,
        }
    }
}

/// A change of state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Snap {
    /// State before.
    pub from: Phase,
    /// State after.
    pub to: Phase,
}

/// Default hysteresis band as a fraction of the distance from the barrier to
/// the nearer of the two minima: wide enough to ignore wobble on the
/// barrier, narrow enough that a unit past it is well on its way.
pub const DEFAULT_BAND_FRACTION: f64 = 0.2;

/// Classifies θa into [`Phase`] with hysteresis about the zero-field barrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseTracker {
    /// The current phase.
    pub phase: Phase,
    /// The zero-field barrier (rad). A unit that is not bistable has none;
    /// 45° is used then so the classification stays defined.
    pub barrier: f64,
    /// Half-width of the hysteresis band (rad).
    pub band: f64,
}

impl PhaseTracker {
    /// A tracker for `unit`, starting in the phase `theta_a` lies in.
    pub fn new(unit: &Unit, theta_a: f64) -> Self {
        let barrier = unit.barrier().unwrap_or(FRAC_PI_4);
        let open = unit.open_angle().unwrap_or(FRAC_PI_2);
        let band = DEFAULT_BAND_FRACTION * barrier.min(open - barrier);
        let phase = if theta_a > barrier {
            Phase::Open
        } else {
            Phase::Closed
        };
        PhaseTracker {
            phase,
            barrier,
            band,
        }
    }

    /// The θa whose crossing would change the phase next.
    pub fn level(&self) -> f64 {
        match self.phase {
            Phase::Closed => self.barrier + self.band,
            Phase::Open => self.barrier - self.band,
        }
    }

    /// An event function for [`crate::integrate::advance`] on `[θa, ω]`:
    /// changes sign when θa crosses [`PhaseTracker::level`].
    pub fn event(&self) -> impl Fn(f64, &[f64; 2]) -> f64 {
        let level = self.level();
        move |_t, x| x[0] - level
    }

    /// Updates the phase from a new θa; the snap if it changed.
    pub fn update(&mut self, theta_a: f64) -> Option<Snap> {
        let to = match self.phase {
            Phase::Closed if theta_a >= self.barrier + self.band => Phase::Open,
            Phase::Open if theta_a <= self.barrier - self.band => Phase::Closed,
            _ => return None,
        };
        let snap = Snap {
            from: self.phase,
            to,
        };
        self.phase = to;
        Some(snap)
    }
}

/// One recorded sample of [`simulate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// State at `t`.
    pub state: UnitState,
    /// Phase at `t`.
    pub phase: Phase,
}

/// What [`simulate`] produced.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct Trace {
    /// A sample at the start and after every step.
    pub samples: Vec<Sample>,
    /// Every snap and the time it happened (s).
    pub snaps: Vec<(f64, Snap)>,
}

/// Integrates the unit alone from `start` over `[0, t_end]` with steps of
/// `dt` under the body-frame field `field(t)`, locating every snap.
pub fn simulate<M: Method>(
    unit: &Unit,
    method: &M,
    start: UnitState,
    t_end: f64,
    dt: f64,
    field: impl Fn(f64) -> [f64; 2],
) -> Result<Trace, Error> {
    let ode = UnitOde {
        unit,
        field,
        q_ext: 0.0,
    };
    let mut tracker = PhaseTracker::new(unit, start.theta_a);
    let mut trace = Trace::default();
    let (mut t, mut x) = (0.0, start.to_array());
    trace.samples.push(Sample {
        t,
        state: start,
        phase: tracker.phase,
    });
    while t < t_end - 1e-12 * t_end.max(1.0) {
        let h = dt.min(t_end - t);
        let g = tracker.event();
        let a = advance(method, &ode, t, &x, h, &[&g])?;
        t = a.t;
        x = a.x;
        if let Some(snap) = tracker.update(x[0]) {
            trace.snaps.push((t, snap));
        }
        trace.samples.push(Sample {
            t,
            state: UnitState::from_array(x),
            phase: tracker.phase,
        });
    }
    Ok(trace)
}

#[cfg(test)]
mod tests;
