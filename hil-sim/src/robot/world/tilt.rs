//! Advancing one unit's tilt angle inside the world: the unit's own dynamics
//! ([`crate::robot::unit::dynamics`]) plus the generalised forces the world
//! adds (a wall), either integrated in time or, at quasi-static fidelity,
//! relaxed to the local energy minimum.

use crate::integrate::{advance, Error, Integrator, Method, Rk4, System};
use crate::robot::unit::dynamics::{acceleration_and_jacobian, acceleration_with, stop_torque};
use crate::robot::unit::energy::Stiffness;
use crate::robot::unit::{PhaseTracker, Snap, Unit, UnitState};

use super::wall::Wall;

/// The unit under a constant body-frame in-plane field, with the wall's
/// force (when the unit is in a channel) as a function of the tilt angle.
pub struct TiltOde<'a> {
    /// The unit.
    pub unit: &'a Unit,
    /// Body-frame in-plane field (T), held over the step.
    pub b_body: [f64; 2],
    /// The wall pressing on the side beams, if any.
    pub wall: Option<&'a Wall>,
    /// The energy's constants of `unit` ([`Stiffness::of`]), taken once per
    /// step rather than per stage.
    pub stiffness: Stiffness,
}

impl TiltOde<'_> {
    /// The world's extra generalised force on θa (N m).
    pub fn q_ext(&self, theta: f64) -> f64 {
        self.wall
            .map_or(0.0, |w| w.tilt_force(self.unit.params.lx_m, theta))
    }

    /// The net static generalised force at rest at `theta` (N m): elastic,
    /// stops, field and wall. Zero at an equilibrium.
    pub fn static_force(&self, theta: f64) -> f64 {
        -self.unit.denergy(theta)
            + stop_torque(self.unit, theta)
            + self.unit.magnetic_force(theta, self.b_body)
            + self.q_ext(theta)
    }
}

impl System<2> for TiltOde<'_> {
    fn derivative(&self, _t: f64, x: &[f64; 2]) -> [f64; 2] {
        let s = UnitState::from_array(*x);
        [
            s.omega,
            acceleration_with(
                self.unit,
                &self.stiffness,
                s,
                self.b_body,
                self.q_ext(s.theta_a),
            ),
        ]
    }

    fn jacobian(&self, _t: f64, x: &[f64; 2]) -> [[f64; 2]; 2] {
        let s = UnitState::from_array(*x);
        let q_ext = self.q_ext(s.theta_a);
        // With the wall's force in the generalised force, so that the row
        // takes its share of dI/dθa.
        let (_, mut row) =
            acceleration_and_jacobian(self.unit, &self.stiffness, s, self.b_body, q_ext);
        if self.wall.is_some() {
            // The wall term is piecewise smooth; a central difference is
            // exact enough for Newton.
            let h = 1e-7;
            let dq = (self.q_ext(s.theta_a + h) - self.q_ext(s.theta_a - h)) / (2.0 * h);
            row[0] += dq / self.unit.params.tilt_inertia(s.theta_a.cos());
        }
        [[0.0, 1.0], row]
    }

    fn derivative_and_jacobian(&self, t: f64, x: &[f64; 2]) -> ([f64; 2], [[f64; 2]; 2]) {
        if self.wall.is_some() {
            return (self.derivative(t, x), self.jacobian(t, x));
        }
        let s = UnitState::from_array(*x);
        let (acc, row) = acceleration_and_jacobian(self.unit, &self.stiffness, s, self.b_body, 0.0);
        ([s.omega, acc], [[0.0, 1.0], row])
    }
}

/// Advances `state` by `dt` from time `t`, locating every snap as an event
/// of `tracker`; appends the snaps with their times to `snaps`.
pub fn integrate(
    ode: &TiltOde<'_>,
    method: &Integrator,
    tracker: &mut PhaseTracker,
    state: &mut UnitState,
    t: f64,
    dt: f64,
    snaps: &mut Vec<(f64, Snap)>,
) -> Result<(), Error> {
    let end = t + dt;
    let (mut now, mut x) = (t, state.to_array());
    // An event ends a sub-step early; the rest of the step follows. A
    // tracker switches level after each snap, so this terminates.
    while end - now > 1e-12 * dt {
        let g = tracker.event();
        let a = match advance(method, ode, now, &x, end - now, &[&g]) {
            // SDIRK2's Newton iteration can cycle when the solution sits on
            // the kink of the closed end stop (θa = 0 at rest under a
            // rounding-level force). RK4 is exact enough there; it is used
            // only when its own stability check accepts the step.
            Err(Error::NewtonFailed { .. }) if Rk4.max_step(ode, now, &x) >= end - now => {
                advance(&Rk4, ode, now, &x, end - now, &[&g])?
            }
            other => other?,
        };
        now = a.t;
        x = a.x;
        if let Some(snap) = tracker.update(x[0]) {
            snaps.push((now, snap));
        }
    }
    *state = UnitState::from_array(x);
    Ok(())
}

/// Largest change of θa in one relaxation iteration (rad): a fold of the
/// local minimum is then crossed in small steps, so the relaxation follows
/// the energy downhill to the other minimum instead of jumping past it.
const RELAX_MAX_STEP: f64 = 0.01;

/// Relaxation iterations allowed per call.
const RELAX_ITERATIONS: usize = 20_000;

/// Quasi-static fidelity: moves θa to the equilibrium reached by going
/// downhill from its current value (a damped Newton iteration on the static
/// force, each move limited to `RELAX_MAX_STEP`), at rest; appends the
/// snaps on the way, at time `t`, to `snaps`.
pub fn relax(
    ode: &TiltOde<'_>,
    tracker: &mut PhaseTracker,
    state: &mut UnitState,
    t: f64,
    snaps: &mut Vec<(f64, Snap)>,
) {
    let mut theta = state.theta_a;
    // Force tolerance (N m): what the end stop exerts over 1e-12 rad, far
    // below any physical force on the unit.
    let tol = 1e-12 * ode.unit.params.contact_stiffness.max(1e-9);
    for _ in 0..RELAX_ITERATIONS {
        let f = ode.static_force(theta);
        if f.abs() <= tol {
            break;
        }
        // Stiffness −df/dθ; where it is not positive (on a barrier or past a
        // fold) take the largest allowed step downhill.
        let k = -ode.derivative_of_static_force(theta);
        let step = if k > 0.0 {
            (f / k).clamp(-RELAX_MAX_STEP, RELAX_MAX_STEP)
        } else {
            RELAX_MAX_STEP * f.signum()
        };
        theta += step;
        if let Some(snap) = tracker.update(theta) {
            snaps.push((t, snap));
        }
        if step.abs() < 1e-15 {
            break;
        }
    }
    *state = UnitState::at_rest(theta);
}

impl TiltOde<'_> {
    /// d(static force)/dθa (N m/rad).
    fn derivative_of_static_force(&self, theta: f64) -> f64 {
        let unit = self.unit;
        let stop = if (0.0..=std::f64::consts::FRAC_PI_2).contains(&theta) {
            0.0
        } else {
            unit.params.contact_stiffness
        };
        let mut k = -unit.d2energy(theta) - stop + unit.dmagnetic_force(theta, self.b_body);
        if let Some(w) = self.wall {
            let lx = unit.params.lx_m;
            let h = 1e-7;
            let dq = (w.tilt_force(lx, theta + h) - w.tilt_force(lx, theta - h)) / (2.0 * h);
            k += dq;
        }
        k
    }
}
