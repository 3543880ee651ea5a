//! Planar rigid-body pose and the rotation between the global and body frames.
//!
//! Fields are given in the global frame of the rig (x, y in the workspace
//! plane, z up). The robot responds in its body frame: X along its length,
//! Y along its width, Z up. The heading `psi` is the angle of body X from
//! global x, counter-clockwise seen from +z. A clockwise turn makes `psi`
//! decrease; after a 90° clockwise turn from `psi = 0`, body Y lies along
//! global +x.

/// Position of a module's centre (m, global) and its heading (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Global x of the centre (m).
    pub x: f64,
    /// Global y of the centre (m).
    pub y: f64,
    /// Heading psi (rad), unwrapped: a full turn counts as 2 pi, not 0.
    pub psi: f64,
}

/// The rotation between the global and body frames at one heading, its
/// sine and cosine taken once for as many vectors as need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    sin: f64,
    cos: f64,
}

impl Rotation {
    /// The rotation at heading `psi` (rad).
    pub fn of(psi: f64) -> Rotation {
        let (sin, cos) = psi.sin_cos();
        Rotation { sin, cos }
    }

    /// A global vector expressed in the body frame (z is shared).
    pub fn to_body(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = (self.sin, self.cos);
        [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
    }

    /// A body-frame vector expressed in the global frame (z is shared).
    pub fn to_global(&self, v: [f64; 3]) -> [f64; 3] {
        let (s, c) = (self.sin, self.cos);
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    }
}

/// A [`Rotation`] kept with the heading it was taken at. A robot on the
/// ground turns only while the field's torque beats its rows' hold, so on
/// most steps its heading is the one of the step before and the sine and
/// cosine need not be taken again; the rotation is the same to the bit as
/// [`Rotation::of`] that heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingCache {
    psi: f64,
    rotation: Rotation,
}

impl Default for HeadingCache {
    fn default() -> Self {
        HeadingCache {
            psi: 0.0,
            rotation: Rotation::of(0.0),
        }
    }
}

impl HeadingCache {
    /// The rotation at heading `psi` (rad): the kept one if `psi` is the
    /// heading it was taken at (bit for bit), else taken and kept.
    pub fn at(&mut self, psi: f64) -> Rotation {
        if psi.to_bits() != self.psi.to_bits() {
            self.psi = psi;
            self.rotation = Rotation::of(psi);
        }
        self.rotation
    }
}

impl Pose {
    /// A global vector expressed in the body frame (z is shared).
    pub fn to_body(&self, v: [f64; 3]) -> [f64; 3] {
        Rotation::of(self.psi).to_body(v)
    }

    /// A body-frame vector expressed in the global frame (z is shared).
    pub fn to_global(&self, v: [f64; 3]) -> [f64; 3] {
        Rotation::of(self.psi).to_global(v)
    }

    /// The global position of a point given in body coordinates (m).
    pub fn point(&self, body: [f64; 2]) -> [f64; 3] {
        let g = self.to_global([body[0], body[1], 0.0]);
        [self.x + g[0], self.y + g[1], 0.0]
    }

    /// Moves the centre by a body-frame displacement `[dX, dY]` (m), with
    /// `rotation` the pose's own ([`Rotation::of`] its heading, or kept by
    /// a [`HeadingCache`]).
    pub fn translate_body_by(&mut self, rotation: Rotation, d: [f64; 2]) {
        let g = rotation.to_global([d[0], d[1], 0.0]);
        self.x += g[0];
        self.y += g[1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn body_and_global_are_inverse_rotations() {
        let p = Pose {
            x: 0.01,
            y: -0.02,
            psi: 0.7,
        };
        let v = [0.3, -1.1, 0.5];
        assert!(close(p.to_global(p.to_body(v)), v));
        assert!(close(p.to_body(p.to_global(v)), v));
    }

    #[test]
    fn after_a_clockwise_quarter_turn_body_y_is_global_x() {
        let p = Pose {
            psi: -FRAC_PI_2,
            ..Pose::default()
        };
        assert!(close(p.to_global([0.0, 1.0, 0.0]), [1.0, 0.0, 0.0]));
        // A global +x field is then a body +Y field.
        assert!(close(p.to_body([0.01, 0.0, 0.0]), [0.0, 0.01, 0.0]));
        let mut q = p;
        q.translate_body_by(Rotation::of(q.psi), [0.0, -0.005]);
        assert!((q.x + 0.005).abs() < 1e-15 && q.y.abs() < 1e-15);
    }

    #[test]
    fn the_kept_rotation_is_the_one_of_the_heading_asked_for() {
        let mut cache = HeadingCache::default();
        for psi in [0.0, 0.0, -0.0, 0.3, 0.3, 1e-300, -FRAC_PI_2, 0.0] {
            assert_eq!(cache.at(psi), Rotation::of(psi), "{psi}");
        }
        assert!(cache.at(f64::NAN).sin.is_nan());
        assert_eq!(cache.at(0.3), Rotation::of(0.3));
    }
}
