//! The vessel wall of the stent demonstration: elastic, then plastic.
//!
//! Project convention (docs/robot-model.md "Stent"): the channel runs along
//! global y and its walls face the robot's side beams (body ±X). Opening the
//! unit pushes each side beam out by the study's beam deflection
//! `δ0 = Lx (sin θa + cos θa − 1)`, so the robot's width across the channel
//! is `robot_width + 2 δ0`.
//!
//! Why the wall is plastic: δ0 is largest at 45°, where the 25 mm robot
//! spans 37.1 mm (the study's 37 mm), and only 1.9 mm a side at the unit's
//! State \[1\] (82°), where it spans 28.8 mm, clear of the 31 mm channel. No
//! open state of the energy model presses an elastic wall at 37 mm: whatever
//! the wall's stiffness, it relaxes to its rest width once the unit has
//! snapped past 45°. The study's wall stays at 37 mm, so it keeps its
//! deformation. The model is the elastic–perfectly plastic element (a spring
//! `k` in series with a Coulomb slider of yield force `F_y`): pressed less than
//! `F_y` the wall deflects elastically and springs back; pressed harder it
//! widens permanently (the plastic set), and on release springs back only by
//! `F_y / k`. Within a step the set is held, so the force
//! `min(k · (span − rest − set), F_y)` is conservative in θa; after the step
//! the set follows the widest span the step reached (a return mapping, as in
//! rate-independent plasticity).

/// A channel whose walls deform elastically, then plastically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Unloaded inner width (m).
    pub rest_width: f64,
    /// Width of the closed robot across the channel (m).
    pub robot_width: f64,
    /// Spring constant of the elastic widening (N/m).
    pub stiffness: f64,
    /// Force (N) beyond which the wall widens permanently; infinite for a
    /// purely elastic wall.
    pub yield_force: f64,
    /// Permanent widening so far (m): the plastic set, the wall's history.
    pub set: f64,
    /// Friction coefficient of the beams on the wall.
    pub mu: f64,
    /// Global y range of the channel (m).
    pub y_range: [f64; 2],
}

/// Side beam deflection δ0 (m) of a unit with facet side `lx` (m) at `theta`.
pub fn bulge(lx: f64, theta: f64) -> f64 {
    lx * (theta.sin() + theta.cos() - 1.0)
}

/// dδ0/dθa (m/rad).
pub fn dbulge(lx: f64, theta: f64) -> f64 {
    lx * (theta.cos() - theta.sin())
}

/// The largest bulge (m) a unit with facet side `lx` reaches while its tilt
/// goes from `theta0` to `theta1` (rad), taken monotonic within one step:
/// δ0 is concave with its maximum at 45°, so it is 45° when the step passes
/// it and the larger end otherwise.
pub fn widest_bulge(lx: f64, theta0: f64, theta1: f64) -> f64 {
    let quarter = std::f64::consts::FRAC_PI_4;
    if theta0.min(theta1) <= quarter && quarter <= theta0.max(theta1) {
        bulge(lx, quarter)
    } else {
        bulge(lx, theta0).max(bulge(lx, theta1))
    }
}

impl Wall {
    /// Whether a module centred at global `y` (m) is inside the channel.
    pub fn contains(&self, y: f64) -> bool {
        (self.y_range[0]..=self.y_range[1]).contains(&y)
    }

    /// The robot's width across the channel (m) with side beam bulge `b` (m).
    pub fn robot_span(&self, b: f64) -> f64 {
        self.robot_width + 2.0 * b
    }

    /// The channel's width (m) with nothing pressing on it: the rest width
    /// plus the plastic set.
    pub fn free_width(&self) -> f64 {
        self.rest_width + self.set
    }

    /// The channel's width (m) with the robot inside at bulge `b`.
    pub fn width(&self, b: f64) -> f64 {
        self.free_width().max(self.robot_span(b))
    }

    /// Elastic widening (m) at bulge `b`: how far the robot pushes the wall
    /// beyond its free width.
    fn elastic(&self, b: f64) -> f64 {
        (self.robot_span(b) - self.free_width()).max(0.0)
    }

    /// Normal force (N) between each wall and the robot at bulge `b`, with
    /// the plastic set held: elastic up to the yield force, then the yield
    /// force.
    pub fn force(&self, b: f64) -> f64 {
        (self.stiffness * self.elastic(b)).min(self.yield_force)
    }

    /// The potential (J) of [`Wall::force`] at bulge `b` with the set held:
    /// `½ k x²` up to the yield, then linear in the widening `x`.
    pub fn energy(&self, b: f64) -> f64 {
        let x = self.elastic(b);
        let k = self.stiffness;
        if k * x <= self.yield_force {
            0.5 * k * x * x
        } else {
            let xy = self.yield_force / k;
            0.5 * self.yield_force * xy + self.yield_force * (x - xy)
        }
    }

    /// Updates the plastic set after a step in which the bulge reached at
    /// most `b_max`: where the wall was pressed beyond its yield force it
    /// keeps all of the widening but the elastic `F_y / k`.
    pub fn yield_to(&mut self, b_max: f64) {
        let x = self.elastic(b_max);
        if self.stiffness * x > self.yield_force {
            self.set += x - self.yield_force / self.stiffness;
        }
    }

    /// Generalised force on the tilt angle (N m) at `theta` for a unit with
    /// facet side `lx`.
    pub fn tilt_force(&self, lx: f64, theta: f64) -> f64 {
        -self.force(bulge(lx, theta)) * 2.0 * dbulge(lx, theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WALL: Wall = Wall {
        rest_width: 0.031,
        robot_width: 0.031,
        stiffness: 5.0,
        yield_force: f64::INFINITY,
        set: 0.0,
        mu: 0.4,
        y_range: [0.0, 0.05],
    };

    #[test]
    fn closed_robot_fits_and_open_robot_widens() {
        let lx = 0.0146;
        assert_eq!(WALL.width(bulge(lx, 0.0)), 0.031);
        assert_eq!(WALL.force(bulge(lx, 0.0)), 0.0);
        let open = 80f64.to_radians();
        let b = bulge(lx, open);
        assert!((WALL.width(b) - (0.031 + 2.0 * b)).abs() < 1e-15);
        // Past 45° the wall pushes the unit further open (toward smaller bulge).
        assert!(WALL.tilt_force(lx, open) > 0.0);
        assert!(WALL.tilt_force(lx, 20f64.to_radians()) < 0.0);
    }

    #[test]
    fn tilt_force_is_minus_the_gradient_of_the_spring_energy() {
        let lx = 0.0146;
        let u = |t: f64| {
            let x = (WALL.robot_span(bulge(lx, t)) - WALL.rest_width).max(0.0);
            0.5 * WALL.stiffness * x * x
        };
        for k in 1..18 {
            let t = (5.0 * k as f64).to_radians();
            let h = 1e-6;
            let fd = -(u(t + h) - u(t - h)) / (2.0 * h);
            assert!((WALL.tilt_force(lx, t) - fd).abs() < 1e-9);
        }
    }

    /// The study's 31 mm channel with a plastic wall, the 25 mm robot.
    fn plastic() -> Wall {
        Wall {
            robot_width: 0.025,
            yield_force: 1e-3,
            ..WALL
        }
    }

    #[test]
    fn an_elastic_wall_springs_back_a_plastic_one_keeps_its_widening() {
        let lx = 0.0146;
        let peak = widest_bulge(lx, 0.0, 80f64.to_radians());
        assert!((peak - lx * (2f64.sqrt() - 1.0)).abs() < 1e-15);
        // Purely elastic: nothing is kept.
        let mut elastic = Wall {
            robot_width: 0.025,
            ..WALL
        };
        elastic.yield_to(peak);
        assert_eq!(elastic.set, 0.0);
        assert_eq!(elastic.width(bulge(lx, 82f64.to_radians())), 0.031);
        // Plastic: the wall keeps the widest span less F_y / k.
        let mut w = plastic();
        let span = w.robot_span(peak);
        assert!(w.force(peak) == w.yield_force);
        w.yield_to(peak);
        let kept = span - w.yield_force / w.stiffness;
        assert!((w.free_width() - kept).abs() < 1e-15, "{}", w.free_width());
        // The open unit (82°) no longer touches it; the set does not relax.
        let open = bulge(lx, 82f64.to_radians());
        assert_eq!(w.force(open), 0.0);
        assert_eq!(w.width(open), kept);
        // Pressing again to the same span is elastic: no further set.
        w.yield_to(peak);
        assert!((w.free_width() - kept).abs() < 1e-15);
        assert!((w.force(peak) - w.yield_force).abs() < 1e-12);
    }

    #[test]
    fn the_plastic_walls_force_is_minus_the_gradient_of_its_energy_at_a_held_set() {
        let lx = 0.0146;
        let w = plastic();
        let u = |t: f64| w.energy(bulge(lx, t));
        for k in 1..18 {
            let t = (5.0 * k as f64).to_radians();
            let h = 1e-7;
            let fd = -(u(t + h) - u(t - h)) / (2.0 * h);
            assert!((w.tilt_force(lx, t) - fd).abs() < 1e-9, "{t}");
        }
    }
}
