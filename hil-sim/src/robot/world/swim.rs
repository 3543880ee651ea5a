//! Swimming: a water region, quadratic drag on the body and two paddles under
//! the left disks.
//!
//! Reduced model (project convention, docs/robot-model.md "Swimming"):
//!
//! * The paddles hang under disks 1 and 2 (body `(−a, +b)` and `(−a, −b)`,
//!   `a = b = arm`), blades facing body X: only the body-X component `u` of a
//!   paddle's velocity through the water makes drag, `−½ ρ C A |u| u`.
//! * The in-plane field yaws the robot (rigid rotation, as on land); the yaw
//!   rate sweeps the two paddles in opposite X directions, so yaw alone
//!   makes no net thrust.
//! * The out-of-plane torque `m_net,Y Bz` rolls the body about body X and
//!   lifts one paddle out of the water, with the same load sharing as the
//!   feet on land ([`super::feet::support`]): a paddle's immersion is its
//!   side's share of the weight over half the weight, at most one.
//! * The body has its mass in its plane and quadratic drag; it floats, so
//!   ground friction does not act in the water.
//! * Its yaw has its inertia (a square sheet of side `2 Lx`) and the water's
//!   drag: the paddles' (above) and the sheet's edges'. A square of half
//!   side `h` turning about its centre moves the point `s` along an edge
//!   (from the edge's middle) normal to that edge at `ω s`, so an edge face
//!   of thickness `t` takes the torque `∫ ½ ρ C t (ω s)² s ds` over
//!   `s` in `[−h, h]`, `ρ C t h⁴ ω²/4`; the four edges (frontal area
//!   `A = 2 h t` each) resist with `k ω|ω|`, `k = ½ ρ C A h³`. On the
//!   ground the yaw is overdamped against the ground instead
//!   (docs/robot-model.md "Rigid rotation").

/// Water and paddle parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Water {
    /// Global x range (m).
    pub x_range: [f64; 2],
    /// Global y range (m).
    pub y_range: [f64; 2],
    /// Density (kg/m³).
    pub density: f64,
    /// Drag coefficient of the body.
    pub body_cd: f64,
    /// Frontal area of the body (m²).
    pub body_area: f64,
    /// Drag coefficient of a paddle.
    pub paddle_cd: f64,
    /// Area of one paddle (m²).
    pub paddle_area: f64,
    /// Offset of each paddle from the body's centre along −X and ±Y (m).
    pub paddle_arm: f64,
}

impl Water {
    /// Whether the global point `(x, y)` (m) is in the water.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x_range[0]..=self.x_range[1]).contains(&x)
            && (self.y_range[0]..=self.y_range[1]).contains(&y)
    }

    /// Drag force (N, body frame) on the body moving at body-frame velocity `v` (m/s).
    pub fn body_drag(&self, v: [f64; 2]) -> [f64; 2] {
        let speed = v[0].hypot(v[1]);
        let k = -0.5 * self.density * self.body_cd * self.body_area * speed;
        [k * v[0], k * v[1]]
    }

    /// Coefficient `k` (N m s²) of the sheet's quadratic yaw drag
    /// `−k ω|ω|` for a sheet of half side `half_side` (m): four edge faces
    /// of the body's frontal area, each point of a face moving normal to
    /// it at `ω s`, `s` its distance from the face's middle, so
    /// `k = ½ ρ C A h³` (the module's doc).
    pub fn yaw_drag_coefficient(&self, half_side: f64) -> f64 {
        0.5 * self.density * self.body_cd * self.body_area * half_side.powi(3)
    }

    /// Body-frame positions of the paddles under disks 1 and 2 (m).
    pub fn paddles(&self) -> [[f64; 2]; 2] {
        let a = self.paddle_arm;
        [[-a, a], [-a, -a]]
    }

    /// Thrust along body X (N) and the yaw torque about the centre (N m) of
    /// the two paddles, for body-frame velocity `v` (m/s), yaw rate `omega`
    /// (rad/s) and immersion `[front, rear]` (0 out of the water .. 1 in it).
    pub fn paddle_force(&self, v: [f64; 2], omega: f64, immersion: [f64; 2]) -> (f64, f64) {
        let mut thrust = 0.0;
        let mut torque = 0.0;
        for (r, depth) in self.paddles().iter().zip(immersion) {
            // Velocity of the paddle: v + omega ẑ × r, its X component.
            let u = v[0] - omega * r[1];
            let f = -0.5 * self.density * self.paddle_cd * self.paddle_area * depth * u.abs() * u;
            thrust += f;
            // Torque of a force along X applied at r: r × (f, 0) = −r_y f.
            torque += -r[1] * f;
        }
        (thrust, torque)
    }
}

/// Immersion of the front and rear paddles from the weight shares of the
/// two sides ([`super::feet::support`]).
pub fn immersion(weight: f64, load: super::feet::Support) -> [f64; 2] {
    let half = 0.5 * weight;
    [(load.front / half).min(1.0), (load.rear / half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::world::feet::support;

    fn water() -> Water {
        Water {
            x_range: [-1.0, 1.0],
            y_range: [-1.0, 1.0],
            density: 1000.0,
            body_cd: 1.2,
            body_area: 1e-4,
            paddle_cd: 1.2,
            paddle_area: 1e-4,
            paddle_arm: 0.0073,
        }
    }

    #[test]
    fn the_yaw_drag_is_the_edge_faces_drag_summed_along_them() {
        // Each of the four edges of a square of half side h, cut into short
        // pieces: a piece at (x, y) moves at ω ẑ × (x, y); only the part
        // normal to its edge face makes pressure drag, ½ ρ C (t ds) u², at
        // the piece's own lever. A face of area A = 2 h t.
        let w = water();
        let (h, omega) = (0.0146, 3.0);
        let t = w.body_area / (2.0 * h);
        let n = 20_000;
        let ds = 2.0 * h / n as f64;
        let mut torque = 0.0;
        for k in 0..n {
            let s = -h + (k as f64 + 0.5) * ds;
            // The edge at x = h (normal x): velocity (−ω s, ω h), normal
            // part −ω s, force along x at (h, s): torque −s F_x.
            let u = -omega * s;
            let f = -0.5 * w.density * w.body_cd * t * ds * u.abs() * u;
            torque += -s * f;
        }
        // Four edges alike by symmetry.
        let summed = 4.0 * torque;
        let k = w.yaw_drag_coefficient(h);
        let model = -k * omega * omega.abs();
        assert!(
            (summed - model).abs() < 1e-6 * model.abs(),
            "{summed} against {model}"
        );
    }

    #[test]
    fn yaw_with_both_paddles_in_makes_no_thrust() {
        let (t, q) = water().paddle_force([0.0, 0.0], 3.0, [1.0, 1.0]);
        assert!(t.abs() < 1e-18);
        // It resists the yaw.
        assert!(q < 0.0);
    }

    #[test]
    fn one_paddle_lifted_makes_thrust_whose_sign_follows_the_yaw() {
        let w = water();
        let front_only = immersion(1.0, support(1.0, -1.0, 1.0));
        assert_eq!(front_only, [1.0, 0.0]);
        let (t1, _) = w.paddle_force([0.0, 0.0], 3.0, front_only);
        let (t2, _) = w.paddle_force([0.0, 0.0], -3.0, front_only);
        assert!(t1 > 0.0 && t2 < 0.0 && (t1 + t2).abs() < 1e-18);
        // Drag opposes motion.
        let d = w.body_drag([0.1, 0.0]);
        assert!(d[0] < 0.0 && d[1] == 0.0);
    }
}
