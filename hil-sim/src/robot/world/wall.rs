//! The compliant vessel wall of the stent demonstration.
//!
//! Project convention (docs/robot-model.md "Stent"): the channel runs along
//! global y and its walls face the robot's side beams (body ±X). Opening the
//! unit pushes each side beam out by the study's beam deflection
//! `δ0 = Lx (sin θa + cos θa − 1)`, so the robot's width across the channel
//! is `robot_width + 2 δ0`. The wall is a massless linear spring: when the
//! robot is wider than the channel it widens the channel to the robot's width
//! and pushes back with `k (width − rest_width)`, a generalised force
//! `−F · 2 dδ0/dθa` on the tilt angle; the same normal force holds the robot
//! in place by friction.

/// A compliant channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Unloaded inner width (m).
    pub rest_width: f64,
    /// Width of the closed robot across the channel (m).
    pub robot_width: f64,
    /// Spring constant of the widening (N/m).
    pub stiffness: f64,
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

impl Wall {
    /// Whether a module centred at global `y` (m) is inside the channel.
    pub fn contains(&self, y: f64) -> bool {
        (self.y_range[0]..=self.y_range[1]).contains(&y)
    }

    /// The robot's width across the channel (m) with side beam bulge `b` (m).
    pub fn robot_span(&self, b: f64) -> f64 {
        self.robot_width + 2.0 * b
    }

    /// The channel's width (m) with the robot inside at bulge `b`.
    pub fn width(&self, b: f64) -> f64 {
        self.rest_width.max(self.robot_span(b))
    }

    /// Normal force (N) between each wall and the robot at bulge `b`.
    pub fn force(&self, b: f64) -> f64 {
        self.stiffness * (self.robot_span(b) - self.rest_width).max(0.0)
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
}
