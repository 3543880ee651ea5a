//! Swimming: a water region, quadratic drag on the body and two paddles under
//! the left disks.
//!
//! Reduced model (project convention, docs/robot-model.md "Swimming"):
//!
//! * The sheet the water sees is the open unit's ([`Sheet`]): four facets
//!   of side `Lx` in two rows along body Y, as far apart as the unit's
//!   kinematics put them (`Lx + Δ`, `Δ = 2 Lx sin θa`: the rows move `±Δ/2`
//!   about the centre as the unit opens). In State \[1\] that sheet is
//!   about twice as long as the closed one, which changes the paddles'
//!   levers, the yaw's inertia and the drag of the sheet's edges.
//! * The paddles hang under disks 1 and 2, at the left facets' centres
//!   (body `(−Lx/2, ±(Lx + Δ)/2)`), blades facing body X: only the body-X
//!   component `u` of a paddle's velocity through the water makes drag,
//!   `−½ ρ C A |u| u`.
//! * The in-plane field yaws the robot (rigid rotation, as on land); the yaw
//!   rate sweeps the two paddles in opposite X directions, so yaw alone
//!   makes no net thrust.
//! * The out-of-plane torque `m_net,Y Bz` rolls the body about body X and
//!   lifts one paddle out of the water, with the same load sharing as the
//!   feet on land ([`super::feet::support`]): a paddle's immersion is its
//!   side's share of the weight over half the weight, at most one.
//! * The body has its mass in its plane and quadratic drag on the sheet's
//!   edge faces (thickness `t`): moving along body X it shows the water
//!   an edge as long as the sheet, along body Y one as wide as it. It
//!   floats, so ground friction does not act in the water.
//! * Its yaw has its inertia (the module's: its mass in the four facets)
//!   and the water's drag: the paddles' (above) and the sheet's edges'.
//!   The drag coefficient is taken on the projected area, as for the
//!   body's translation: a strip of the sheet across it, at `s` from the
//!   centre, moves normal to its two end faces at `ω s` and makes
//!   `½ ρ C (t ds) (ω s)²` (front face and wake together). A rectangle of
//!   half sides `hx`, `hy` therefore takes `∫ ½ ρ C t ω² s² |s| ds` over
//!   `s` in `[−hy, hy]` on the strips along X and the same over
//!   `[−hx, hx]` on those along Y: it resists with `k ω|ω|`,
//!   `k = ¼ ρ C t (hx⁴ + hy⁴)`. On the ground the yaw is overdamped
//!   against the ground instead (docs/robot-model.md "Rigid rotation").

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
    /// Thickness of the sheet, the height of its edge faces (m).
    pub sheet_thickness: f64,
    /// Drag coefficient of a paddle.
    pub paddle_cd: f64,
    /// Area of one paddle (m²).
    pub paddle_area: f64,
    /// Added mass of a paddle moving flat-on, over `ρ A^{3/2}`.
    pub paddle_added_mass_coefficient: f64,
}

/// A floating body's in-plane motion (body frame) and the inertia it has
/// of its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floating {
    /// Mass (kg).
    pub mass: f64,
    /// Yaw inertia about the centre (kg m²).
    pub inertia: f64,
    /// Velocity of the centre, body frame (m/s).
    pub velocity: [f64; 2],
    /// Yaw rate (rad/s).
    pub yaw_rate: f64,
}

/// The unit's sheet as the water sees it: four facets of side `facet` in
/// two rows `row_spacing` apart (centre to centre) along body Y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sheet {
    /// Side of a facet, `Lx` (m).
    pub facet: f64,
    /// Distance between the rows' centres along body Y (m).
    pub row_spacing: f64,
}

impl Sheet {
    /// Half sides `[hx, hy]` (m) of the sheet's outline: two facets wide
    /// along body X, the rows' spacing plus a facet long along body Y.
    pub fn half_sides(&self) -> [f64; 2] {
        [self.facet, 0.5 * (self.row_spacing + self.facet)]
    }

    /// Body-frame positions of the paddles (m), under disks 1 and 2: the
    /// left facets' centres.
    pub fn paddles(&self) -> [[f64; 2]; 2] {
        let (a, b) = (0.5 * self.facet, 0.5 * self.row_spacing);
        [[-a, b], [-a, -b]]
    }
}

impl Water {
    /// Whether the global point `(x, y)` (m) is in the water.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x_range[0]..=self.x_range[1]).contains(&x)
            && (self.y_range[0]..=self.y_range[1]).contains(&y)
    }

    /// Drag force (N, body frame) on the sheet moving at body-frame
    /// velocity `v` (m/s): each component against the edge faces normal to
    /// it, `2 hy t` along X and `2 hx t` along Y.
    pub fn body_drag(&self, sheet: &Sheet, v: [f64; 2]) -> [f64; 2] {
        let [hx, hy] = sheet.half_sides();
        let speed = v[0].hypot(v[1]);
        let k = -0.5 * self.density * self.body_cd * self.sheet_thickness * speed;
        [k * 2.0 * hy * v[0], k * 2.0 * hx * v[1]]
    }

    /// Coefficient `k` (N m s²) of the sheet's quadratic yaw drag
    /// `−k ω|ω|`: each strip across the sheet, at `s` from the centre,
    /// moves normal to its end faces at `ω s` and takes the drag of its
    /// projected area `t ds`, so `k = ¼ ρ C t (hx⁴ + hy⁴)` (the module's
    /// doc).
    pub fn yaw_drag_coefficient(&self, sheet: &Sheet) -> f64 {
        let [hx, hy] = sheet.half_sides();
        0.25 * self.density * self.body_cd * self.sheet_thickness * (hx.powi(4) + hy.powi(4))
    }

    /// Thrust along body X (N) and the yaw torque about the centre (N m) of
    /// the two paddles under `sheet`, for body-frame velocity `v` (m/s),
    /// yaw rate `omega` (rad/s) and immersion `[front, rear]` (0 out of the
    /// water .. 1 in it).
    pub fn paddle_force(
        &self,
        sheet: &Sheet,
        v: [f64; 2],
        omega: f64,
        immersion: [f64; 2],
    ) -> (f64, f64) {
        let mut thrust = 0.0;
        let mut torque = 0.0;
        for (r, depth) in sheet.paddles().iter().zip(immersion) {
            // Velocity of the paddle: v + omega ẑ × r, its X component.
            let u = v[0] - omega * r[1];
            let f = -0.5 * self.density * self.paddle_cd * self.paddle_area * depth * u.abs() * u;
            thrust += f;
            // Torque of a force along X applied at r: r × (f, 0) = −r_y f.
            torque += -r[1] * f;
        }
        (thrust, torque)
    }

    /// Added mass (kg) of one paddle, blade flat-on to its motion: the
    /// water it carries along, `K ρ A^{3/2}` (for a square plate in open
    /// water K = 0.48, that of the disk of the same area, `8/3 ρ R³`).
    pub fn paddle_added_mass(&self) -> f64 {
        self.paddle_added_mass_coefficient * self.density * self.paddle_area.powf(1.5)
    }

    /// The floating body's velocity and yaw rate after a step `h` (s)
    /// under the magnetic yaw torque `torque` (N m), with the paddles
    /// immersed by `immersion` now and by `before` during the last step.
    ///
    /// Semi-implicit Euler on the body-frame momenta of the body and the
    /// water its paddles carry (Kirchhoff's equations: the frame turns
    /// with the body, and a body whose mass differs along its axes feels
    /// the Munk moment `v × P`). A paddle entering the water takes up water
    /// at rest (the momentum is kept, the body slows); one leaving it
    /// leaves its water's momentum behind (the velocity is kept): the
    /// momenta start from the smaller immersion of the two. The sheet's
    /// quadratic yaw drag is taken implicitly in its linearisation; the
    /// caller turns the body by `h` times the new yaw rate and takes the
    /// new body-frame velocity in the new heading.
    pub fn advance(
        &self,
        sheet: &Sheet,
        body: Floating,
        torque: f64,
        immersion: [f64; 2],
        before: [f64; 2],
        h: f64,
    ) -> Floating {
        let ([vx, vy], w) = (body.velocity, body.yaw_rate);
        let a = self.paddle_added_mass();
        let kept = [before[0].min(immersion[0]), before[1].min(immersion[1])];
        let [mxx, c, mww] = mass_matrix(a, sheet, &body, kept);
        let (px, py, l) = (mxx * vx - c * w, body.mass * vy, mww * w - c * vx);
        let (thrust, paddle_torque) = self.paddle_force(sheet, [vx, vy], w, immersion);
        let drag = self.body_drag(sheet, [vx, vy]);
        let k = self.yaw_drag_coefficient(sheet);
        let px1 = px + h * (drag[0] + thrust + w * py);
        let py1 = py + h * (drag[1] - w * px);
        let l1 = l + h * (torque + paddle_torque + vy * px - vx * py + k * w * w.abs());
        let [mxx, c, mww] = mass_matrix(a, sheet, &body, immersion);
        let mww = mww + 2.0 * h * k * w.abs();
        let det = mxx * mww - c * c;
        Floating {
            velocity: [(mww * px1 + c * l1) / det, py1 / body.mass],
            yaw_rate: (c * px1 + mxx * l1) / det,
            ..body
        }
    }
}

/// The body and the water its paddles carry, `[m_XX, c, m_ψψ]`: the mass
/// matrix `[[m_XX, −c], [−c, m_ψψ]]` of body-X velocity and yaw rate. A
/// paddle at `(·, ±b)` moves along body X at `v_X ∓ ω b`, so its added
/// mass `a` (kg, times its immersion) adds `a` to `m_XX`, `a b²` to `m_ψψ`
/// and `±a b` to `c`. Body Y is edge-on to the blades: no added mass.
fn mass_matrix(a: f64, sheet: &Sheet, body: &Floating, immersion: [f64; 2]) -> [f64; 3] {
    let b = 0.5 * sheet.row_spacing;
    let (sum, diff) = (immersion[0] + immersion[1], immersion[0] - immersion[1]);
    [
        body.mass + a * sum,
        a * b * diff,
        body.inertia + a * b * b * sum,
    ]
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
            sheet_thickness: 0.004,
            paddle_cd: 1.2,
            paddle_area: 1e-4,
            paddle_added_mass_coefficient: 0.48,
        }
    }

    /// The unit of Lx = 14.6 mm open to 82°: rows `Lx + 2 Lx sin θa` apart.
    fn open_sheet() -> Sheet {
        let lx = 0.0146;
        Sheet {
            facet: lx,
            row_spacing: lx + 2.0 * lx * 82f64.to_radians().sin(),
        }
    }

    /// The drag on the sheet's four edge faces, cut into short pieces: a
    /// piece at `p` on a face of outward normal `n` moves at `v + ω ẑ × p`;
    /// only the part normal to its face makes pressure drag, and only on
    /// a face moving into the water, `½ ρ C (t ds) u²`, at the piece's own
    /// lever: the coefficient is the projected area's, which counts the
    /// wake behind the opposite face. Returns the force (body frame) and
    /// the torque.
    fn edge_drag_summed(w: &Water, sheet: &Sheet, v: [f64; 2], omega: f64) -> ([f64; 2], f64) {
        let [hx, hy] = sheet.half_sides();
        let n = 20_000;
        let (mut force, mut torque) = ([0.0; 2], 0.0);
        // Each face: its middle, its outward normal and its half length; a
        // point of it lies at `middle + s ẑ × normal`.
        let faces = [
            ([hx, 0.0], [1.0, 0.0], hy),
            ([-hx, 0.0], [-1.0, 0.0], hy),
            ([0.0, hy], [0.0, 1.0], hx),
            ([0.0, -hy], [0.0, -1.0], hx),
        ];
        for (middle, normal, half) in faces {
            let ds = 2.0 * half / n as f64;
            for k in 0..n {
                let s = -half + (k as f64 + 0.5) * ds;
                let p = [middle[0] - s * normal[1], middle[1] + s * normal[0]];
                let vel = [v[0] - omega * p[1], v[1] + omega * p[0]];
                let u = vel[0] * normal[0] + vel[1] * normal[1];
                if u <= 0.0 {
                    continue; // the face moves away from the water: its wake
                }
                let f = -0.5 * w.density * w.body_cd * w.sheet_thickness * ds * u * u;
                let fv = [f * normal[0], f * normal[1]];
                force[0] += fv[0];
                force[1] += fv[1];
                torque += p[0] * fv[1] - p[1] * fv[0];
            }
        }
        (force, torque)
    }

    #[test]
    fn the_yaw_drag_is_the_edge_faces_drag_summed_along_them() {
        let w = water();
        for sheet in [
            Sheet {
                facet: 0.0146,
                row_spacing: 0.0146,
            },
            open_sheet(),
        ] {
            let omega = 3.0;
            let (_, summed) = edge_drag_summed(&w, &sheet, [0.0; 2], omega);
            let model = -w.yaw_drag_coefficient(&sheet) * omega * omega.abs();
            assert!(
                (summed - model).abs() < 1e-6 * model.abs(),
                "{summed} against {model}"
            );
        }
        // The open sheet, twice as long, resists a turn about eight times
        // as much: (1 + 2⁴) / 2 for a 1:2 rectangle.
        let closed = Sheet {
            facet: 0.0146,
            row_spacing: 0.0146,
        };
        let ratio = w.yaw_drag_coefficient(&open_sheet()) / w.yaw_drag_coefficient(&closed);
        assert!((7.0..9.0).contains(&ratio), "{ratio}");
    }

    #[test]
    fn the_body_drag_is_the_edge_faces_drag_along_either_axis() {
        let w = water();
        let sheet = open_sheet();
        for v in [[0.1, 0.0], [0.0, -0.1]] {
            let (summed, _) = edge_drag_summed(&w, &sheet, v, 0.0);
            let model = w.body_drag(&sheet, v);
            for (a, b) in summed.iter().zip(model) {
                assert!(
                    (a - b).abs() <= 1e-9 * b.abs().max(1e-12),
                    "{summed:?} against {model:?}"
                );
            }
        }
        // Moving along body X it shows the long edge.
        let along_x = w.body_drag(&sheet, [0.1, 0.0])[0];
        let along_y = w.body_drag(&sheet, [0.0, 0.1])[1];
        assert!(along_x < along_y && along_y < 0.0);
    }

    #[test]
    fn the_paddles_sit_under_the_left_disks_of_the_open_rows() {
        let sheet = open_sheet();
        let [front, rear] = sheet.paddles();
        assert_eq!(front, [-0.0073, 0.5 * sheet.row_spacing]);
        assert_eq!(rear, [-0.0073, -0.5 * sheet.row_spacing]);
        // Open to 82°, the rows are nearly three facets apart.
        assert!((front[1] / 0.0146 - 1.49).abs() < 0.01, "{front:?}");
    }

    #[test]
    fn yaw_with_both_paddles_in_makes_no_thrust() {
        let (t, q) = water().paddle_force(&open_sheet(), [0.0, 0.0], 3.0, [1.0, 1.0]);
        assert!(t.abs() < 1e-18);
        // It resists the yaw.
        assert!(q < 0.0);
    }

    #[test]
    fn one_paddle_lifted_makes_thrust_whose_sign_follows_the_yaw() {
        let (w, sheet) = (water(), open_sheet());
        let front_only = immersion(1.0, support(1.0, -1.0, 1.0));
        assert_eq!(front_only, [1.0, 0.0]);
        let (t1, _) = w.paddle_force(&sheet, [0.0, 0.0], 3.0, front_only);
        let (t2, _) = w.paddle_force(&sheet, [0.0, 0.0], -3.0, front_only);
        assert!(t1 > 0.0 && t2 < 0.0 && (t1 + t2).abs() < 1e-18);
        // Drag opposes motion.
        let d = w.body_drag(&sheet, [0.1, 0.0]);
        assert!(d[0] < 0.0 && d[1] == 0.0);
    }

    /// Drag-free water: only the paddles' added mass acts.
    fn inviscid() -> Water {
        Water {
            body_cd: 0.0,
            paddle_cd: 0.0,
            paddle_added_mass_coefficient: 0.48,
            ..water()
        }
    }

    fn body() -> Floating {
        Floating {
            mass: 0.5e-3,
            inertia: 2.8e-7,
            velocity: [0.1, 0.03],
            yaw_rate: 4.0,
        }
    }

    #[test]
    fn without_drag_the_body_and_its_water_keep_their_energy_and_momentum() {
        // One paddle in (the coupled case): Kirchhoff's equations keep the
        // kinetic energy ½ vᵀ M v and the momentum's size in the global
        // frame, whatever the frame's turning.
        let (w, sheet) = (inviscid(), open_sheet());
        let immersion = [1.0, 0.0];
        let energy = |b: &Floating| {
            let [mxx, c, mww] = mass_matrix(w.paddle_added_mass(), &sheet, b, immersion);
            let [vx, vy] = b.velocity;
            let om = b.yaw_rate;
            0.5 * (mxx * vx * vx + b.mass * vy * vy + mww * om * om) - c * vx * om
        };
        let momentum = |b: &Floating| {
            let [mxx, c, _] = mass_matrix(w.paddle_added_mass(), &sheet, b, immersion);
            (mxx * b.velocity[0] - c * b.yaw_rate).hypot(b.mass * b.velocity[1])
        };
        let mut b = body();
        let (e0, p0) = (energy(&b), momentum(&b));
        let h = 1e-6;
        for _ in 0..200_000 {
            b = w.advance(&sheet, b, 0.0, immersion, immersion, h);
        }
        assert!(
            (energy(&b) - e0).abs() < 1e-3 * e0,
            "{} against {e0}",
            energy(&b)
        );
        assert!(
            (momentum(&b) - p0).abs() < 1e-3 * p0,
            "{} against {p0}",
            momentum(&b)
        );
    }

    #[test]
    fn a_paddle_entering_takes_up_water_at_rest_and_one_leaving_leaves_it() {
        let (w, sheet) = (inviscid(), open_sheet());
        let still = Floating {
            yaw_rate: 0.0,
            velocity: [0.1, 0.0],
            ..body()
        };
        let a = w.paddle_added_mass();
        assert!((a - 0.48 * 1000.0 * 1e-6).abs() < 1e-12, "{a}");
        // Both paddles enter: the momentum m v is shared with 2 a of water.
        let entered = w.advance(&sheet, still, 0.0, [1.0, 1.0], [0.0, 0.0], 1e-6);
        let want = still.mass * 0.1 / (still.mass + 2.0 * a);
        assert!((entered.velocity[0] - want).abs() < 1e-9, "{entered:?}");
        assert!(entered.yaw_rate.abs() < 1e-12);
        // They leave again: the water keeps its momentum, the body its velocity.
        let left = w.advance(&sheet, entered, 0.0, [0.0, 0.0], [1.0, 1.0], 1e-6);
        assert!((left.velocity[0] - entered.velocity[0]).abs() < 1e-12);
        // Without added mass the step is the plain one: m dv = F dt.
        let bare = Water {
            paddle_added_mass_coefficient: 0.0,
            ..water()
        };
        let next = bare.advance(&sheet, still, 0.0, [1.0, 0.0], [1.0, 0.0], 1e-4);
        let drag = bare.body_drag(&sheet, still.velocity)[0]
            + bare.paddle_force(&sheet, still.velocity, 0.0, [1.0, 0.0]).0;
        assert!((next.velocity[0] - (0.1 + 1e-4 * drag / still.mass)).abs() < 1e-15);
    }

    #[test]
    fn a_torque_turns_the_body_with_its_paddles_water_and_one_paddle_couples_the_yaw_to_body_x() {
        // At rest in drag-free water, one step of a yaw torque with only the
        // front paddle in: the mass matrix [[m + a, −a b], [−a b, I + a b²]]
        // (b half the rows' spacing) takes the impulse h τ on the yaw.
        let (w, sheet) = (inviscid(), open_sheet());
        let rest = Floating {
            velocity: [0.0; 2],
            yaw_rate: 0.0,
            ..body()
        };
        let (h, tau) = (1e-4, 1e-3);
        let (a, b) = (0.48 * 1000.0 * 1e-6, 0.5 * sheet.row_spacing);
        let (mxx, c, mww) = (rest.mass + a, a * b, rest.inertia + a * b * b);
        let det = mxx * mww - c * c;
        let next = w.advance(&sheet, rest, tau, [1.0, 0.0], [1.0, 0.0], h);
        let (omega, vx) = (h * tau * mxx / det, h * tau * c / det);
        assert!((next.yaw_rate - omega).abs() < 1e-12 * omega, "{next:?}");
        assert!((next.velocity[0] - vx).abs() < 1e-12 * vx, "{next:?}");
        // The other paddle in instead: the coupling changes sign.
        let other = w.advance(&sheet, rest, tau, [0.0, 1.0], [0.0, 1.0], h);
        assert!((other.velocity[0] + vx).abs() < 1e-12 * vx, "{other:?}");
        // Both in: no coupling, twice the paddles' inertia.
        let both = w.advance(&sheet, rest, tau, [1.0, 1.0], [1.0, 1.0], h);
        let omega = h * tau / (rest.inertia + 2.0 * a * b * b);
        assert!((both.yaw_rate - omega).abs() < 1e-12 * omega, "{both:?}");
        assert!(both.velocity[0].abs() < 1e-18);
    }

    #[test]
    fn the_yaw_drag_of_the_paddles_and_the_edges_slows_the_turn_implicitly() {
        // Without added mass, a turning body with both paddles in: the
        // paddles' torque taken at the step's start, the sheet's edge drag
        // `−k ω|ω|` in its linearisation about it,
        // ω₁ = (I ω₀ + h (τ_p + k ω₀|ω₀|)) / (I + 2 h k |ω₀|).
        let w = Water {
            paddle_added_mass_coefficient: 0.0,
            ..water()
        };
        let sheet = open_sheet();
        let turning = Floating {
            velocity: [0.0; 2],
            yaw_rate: 30.0,
            ..body()
        };
        let h = 1e-4;
        let k = w.yaw_drag_coefficient(&sheet);
        let (_, paddles) = w.paddle_force(&sheet, [0.0; 2], 30.0, [1.0, 1.0]);
        assert!(paddles < 0.0);
        let (i, w0) = (turning.inertia, 30.0);
        let want = (i * w0 + h * (paddles + k * w0 * w0)) / (i + 2.0 * h * k * w0);
        let next = w.advance(&sheet, turning, 0.0, [1.0, 1.0], [1.0, 1.0], h);
        assert!(
            (next.yaw_rate - want).abs() < 1e-12 * want,
            "{next:?} against {want}"
        );
        assert!(next.yaw_rate < w0);
    }
}
