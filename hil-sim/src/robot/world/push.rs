//! Energy release into a pushed cylinder (demonstration 6).
//!
//! Reduced model (project convention, docs/robot-model.md "Push"): along the
//! module's body Y the robot is two rows of facets of half its mass each,
//! `Lx + Δ(θa)` apart (Δ = 2 Lx sin θa, the unit's extension), both on the
//! ground with regularised Coulomb friction. The cylinder lies in front of
//! the front row and is touched through a stiff elastic contact.
//!
//! The cylinder rolls: it has its spin Ω as a state and its moment of
//! inertia `I_c = k m r²` (`k` = ½, a solid cylinder). The contact force is
//! normal to its surface, so its line passes through the axis and it exerts
//! no torque: a push alone makes the cylinder slide without spinning. The
//! ground's friction acts on the slip `v_c − Ω r` of its lowest line
//! (regularised Coulomb, `μ_c m g`), decelerating the slide and spinning the
//! cylinder up until it rolls (at 2/3 of a struck solid cylinder's speed, a
//! third of its energy spent sliding); rolling, it is slowed by the rolling
//! resistance, a torque `C_rr m g r` against Ω, so that
//! `(m + I_c/r²) v' = −C_rr m g`. The generalised coordinates are θa and the rear
//! row's position; the Lagrangian couples them through the front row's
//! velocity `v_r + Δ' θa'`, so the load of the rows and the cylinder slows
//! the snap exactly as their inertia demands:
//!
//! ```text
//! (I + m_f Δ'²) θa'' + m_f Δ' v_r' = Q_unit + Δ' (F_front − F_c) − m_f Δ' Δ'' θa'²
//! m_f Δ' θa'' + (m_r + m_f) v_r'  = F_rear + F_front − F_c − m_f Δ'' θa'²
//! m_c v_c' = F_c + f,   f = −μ_c m_c g tanh((v_c − Ω r) / v_slip)
//! I_c Ω'   = −f r − C_rr m_c g r tanh(Ω r / v_slip)
//! ```
//!
//! with `Q_unit` everything the unit's own dynamics puts on θa (elastic,
//! stops, damping, field), `F_c = k_c max(0, overlap)` the contact force.
//! An optional backstop (the robot braced against a wall) adds the same kind
//! of contact force on the rear row.

use crate::integrate::System;
use crate::robot::unit::dynamics::stop_torque;
use crate::robot::unit::Unit;

use super::feet::{Friction, Support};

/// Standard gravity (m/s²).
pub const G: f64 = 9.81;

/// The cylinder and its contact (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// Mass (kg).
    pub mass: f64,
    /// Sliding friction coefficient on the ground.
    pub mu: f64,
    /// Radius (m).
    pub radius: f64,
    /// Moment of inertia about its axis over `m r²` (½: solid).
    pub inertia_factor: f64,
    /// Rolling resistance coefficient `C_rr`: the rolling resistance
    /// torque over `m g r`.
    pub rolling_resistance: f64,
    /// Stiffness of the elastic contact with the front row (N/m).
    pub contact_stiffness: f64,
    /// Initial gap to the front row (m).
    pub gap: f64,
    /// Position (m, along body Y) of a fixed stop behind the rear row, if
    /// any; it pushes back with the same contact stiffness.
    pub backstop: Option<f64>,
}

/// The coupled robot–cylinder system along body Y. State
/// `[θa, θa', y_rear, v_rear, y_cyl, v_cyl, Ω_cyl]`, positions (m) along
/// body Y from the module's initial centre; `y_cyl` is the cylinder's rear
/// face, `Ω_cyl` its spin (rad/s, positive rolling toward +Y).
pub struct PushOde<'a> {
    /// The unit.
    pub unit: &'a Unit,
    /// Body-frame in-plane field (T), held over the step.
    pub b_body: [f64; 2],
    /// Mass of the robot (kg).
    pub robot_mass: f64,
    /// Normal loads of the rows.
    pub load: Support,
    /// Ground friction of the rows.
    pub friction: Friction,
    /// The cylinder.
    pub cylinder: &'a Cylinder,
}

impl PushOde<'_> {
    /// The front row's position (m) for tilt `theta` and rear row `y_rear`.
    pub fn front(&self, theta: f64, y_rear: f64) -> f64 {
        y_rear + self.unit.row_spacing(theta)
    }

    /// Contact force between front row and cylinder (N).
    pub fn contact_force(&self, x: &[f64; 7]) -> f64 {
        let overlap = self.front(x[0], x[2]) - x[4];
        self.cylinder.contact_stiffness * overlap.max(0.0)
    }
}

impl System<7> for PushOde<'_> {
    fn derivative(&self, _t: f64, x: &[f64; 7]) -> [f64; 7] {
        let [theta, omega, _y_r, v_r, _y_c, v_c, spin] = *x;
        let unit = self.unit;
        let p = &unit.params;
        let m_half = 0.5 * self.robot_mass;
        let lx = p.lx_m;
        let d1 = 2.0 * lx * theta.cos();
        let d2 = -2.0 * lx * theta.sin();
        let v_f = v_r + d1 * omega;
        let fr = &self.friction;
        let f_front = -fr.mu * self.load.front * (v_f / fr.v_slip).tanh();
        let cyl = self.cylinder;
        let f_stop = cyl
            .backstop
            .map_or(0.0, |y0| cyl.contact_stiffness * (y0 - x[2]).max(0.0));
        let f_rear = -fr.mu * self.load.rear * (v_r / fr.v_slip).tanh() + f_stop;
        let f_c = self.contact_force(x);
        let q_unit = -unit.denergy(theta) + stop_torque(unit, theta) - p.damping * omega
            + unit.magnetic_force(theta, self.b_body);
        // Mass matrix and right-hand side of the two robot equations.
        let a11 = p.inertia + m_half * d1 * d1;
        let a12 = m_half * d1;
        let a22 = 2.0 * m_half;
        let r1 = q_unit + d1 * (f_front - f_c) - m_half * d1 * d2 * omega * omega;
        let r2 = f_rear + f_front - f_c - m_half * d2 * omega * omega;
        let det = a11 * a22 - a12 * a12;
        let alpha = (r1 * a22 - a12 * r2) / det;
        let acc_r = (a11 * r2 - a12 * r1) / det;
        // The ground under the cylinder: friction on the slip of its lowest
        // line, and the rolling resistance against its spin.
        let (r, weight) = (cyl.radius, cyl.mass * G);
        let f_cyl = -cyl.mu * weight * ((v_c - spin * r) / fr.v_slip).tanh();
        let rolling = cyl.rolling_resistance * weight * r * (spin * r / fr.v_slip).tanh();
        let i_c = cyl.inertia_factor * cyl.mass * r * r;
        let acc_c = (f_c + f_cyl) / cyl.mass;
        let acc_spin = (-f_cyl * r - rolling) / i_c;
        [omega, alpha, v_r, acc_r, v_c, acc_c, acc_spin]
    }

    fn jacobian(&self, t: f64, x: &[f64; 7]) -> [[f64; 7]; 7] {
        // Central differences with a step scaled to each variable's size
        // (lengths of millimetres, angles of radians, rates of 1e-2).
        let mut jac = [[0.0; 7]; 7];
        for j in 0..7 {
            let h = f64::EPSILON.cbrt()
                * x[j]
                    .abs()
                    .max(if j % 2 == 0 && j < 6 { 1e-3 } else { 1e-2 });
            let (mut xp, mut xm) = (*x, *x);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (self.derivative(t, &xp), self.derivative(t, &xm));
            for i in 0..7 {
                jac[i][j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        jac
    }
}
