//! The four magnetic disks: magnetisation per disk, moments, torques and the
//! generalised force they put on the tilt angle.
//!
//! Convention (physics.md §2, project convention): facets 1..4 are numbered
//! counter-clockwise from the top left; facets 1 and 3 turn by +θa, facets 2
//! and 4 by −θa ([`SIGNS`]), and a disk's magnetisation turns with its facet.
//! Disk i at tilt θa points along φ_i = φ_i0 + s_i θa in the body frame.
//!
//! The in-plane torque on disk i is τ_i = m B sin(β − φ_i) (β the field's
//! direction) and the virtual work of the field is Σ τ_i dφ_i = Σ s_i τ_i dθa,
//! so the generalised force is Q = Σ s_i m B sin(β − φ_i). Equivalently
//! Q = d(m_net · B)/dθa, which the tests check.

/// Rotation sense of each facet as the unit opens: s_i = +1, −1, +1, −1.
pub const SIGNS: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// Magnetisation direction of each disk at θa = 0, in the body frame
/// (X along the robot's length, Y along its width), radians from +X.
///
/// The cosine and sine of each angle are taken once, when it is built: the
/// moments at any tilt then follow from one `sin_cos` of θa by the angle
/// sum, cos(φ0 + s θ) = cos φ0 cos θ − s sin φ0 sin θ, instead of four (the
/// world evaluates them several times per step and module).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "Angles", into = "Angles")]
pub struct Magnetisation {
    /// Angle of disk 1..4 from body +X (rad), counter-clockwise positive.
    angles_rad: [f64; 4],
    /// `[cos φ_i0, sin φ_i0]` per disk.
    trig: [[f64; 2]; 4],
    /// Σ cos φ_i0, Σ sin φ_i0, Σ s_i cos φ_i0, Σ s_i sin φ_i0.
    sums: [f64; 4],
}

/// The serialised form of a [`Magnetisation`]: its angles alone.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct Angles {
    angles_rad: [f64; 4],
}

impl From<Angles> for Magnetisation {
    fn from(a: Angles) -> Self {
        Magnetisation::from_rad(a.angles_rad)
    }
}

impl From<Magnetisation> for Angles {
    fn from(m: Magnetisation) -> Self {
        Angles {
            angles_rad: m.angles_rad,
        }
    }
}

impl Magnetisation {
    /// YS (symmetric about Y): +X, −X, +X, −X. Switches under body +Y fields.
    pub fn ys() -> Self {
        Magnetisation::from_deg([0.0, 180.0, 0.0, 180.0])
    }

    /// XS (symmetric about X): −Y, +Y, −Y, +Y. Switches under body +X fields.
    pub fn xs() -> Self {
        Magnetisation::from_deg([-90.0, 90.0, -90.0, 90.0])
    }

    /// Any arrangement, angles in degrees from body +X.
    pub fn from_deg(deg: [f64; 4]) -> Self {
        Magnetisation::from_rad(deg.map(f64::to_radians))
    }

    /// Any arrangement, angles in radians from body +X.
    pub fn from_rad(angles_rad: [f64; 4]) -> Self {
        let trig = angles_rad.map(|a| {
            let (s, c) = a.sin_cos();
            [c, s]
        });
        let mut sums = [0.0; 4];
        for (t, s) in trig.iter().zip(SIGNS) {
            sums[0] += t[0];
            sums[1] += t[1];
            sums[2] += s * t[0];
            sums[3] += s * t[1];
        }
        Magnetisation {
            angles_rad,
            trig,
            sums,
        }
    }

    /// Angle of disk 1..4 from body +X at θa = 0 (rad).
    pub fn angles_rad(&self) -> [f64; 4] {
        self.angles_rad
    }

    /// Direction φ_i of each disk at tilt `theta` (rad).
    pub fn directions(&self, theta: f64) -> [f64; 4] {
        let mut out = [0.0; 4];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.angles_rad[i] + SIGNS[i] * theta;
        }
        out
    }
}

impl Default for Magnetisation {
    fn default() -> Self {
        Magnetisation::ys()
    }
}

/// In-plane moment of each disk (A m²), body frame, for disk moment `m`.
pub fn disk_moments(mag: &Magnetisation, m: f64, theta: f64) -> [[f64; 2]; 4] {
    let (s, c) = theta.sin_cos();
    let mut out = [[0.0; 2]; 4];
    for ((o, t), si) in out.iter_mut().zip(&mag.trig).zip(SIGNS) {
        *o = [
            m * (t[0] * c - si * t[1] * s),
            m * (t[1] * c + si * t[0] * s),
        ];
    }
    out
}

/// Sum of the disk moments (A m²), body frame.
pub fn net_moment(mag: &Magnetisation, m: f64, theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    net_moment_sc(mag, m, s, c)
}

/// [`net_moment`] from the sine and cosine of the tilt.
pub fn net_moment_sc(mag: &Magnetisation, m: f64, s: f64, c: f64) -> [f64; 2] {
    let [sc, ss, sgc, sgs] = mag.sums;
    [m * (c * sc - s * sgs), m * (c * ss + s * sgc)]
}

/// Generalised force Q on θa (N m) from an in-plane body-frame field (T):
/// Q = Σ s_i (m_i × B)_z.
pub fn generalised_force(mag: &Magnetisation, m: f64, theta: f64, b: [f64; 2]) -> f64 {
    let (s, c) = theta.sin_cos();
    generalised_force_sc(mag, m, s, c, b)
}

/// [`generalised_force`] from the sine and cosine of the tilt: with
/// s_i² = 1, Σ s_i (m_i × B)_z = m [cos θ (Σ s_i cos φ_i0 B_y − Σ s_i sin φ_i0
/// B_x) − sin θ (Σ sin φ_i0 B_y + Σ cos φ_i0 B_x)].
pub fn generalised_force_sc(mag: &Magnetisation, m: f64, s: f64, c: f64, b: [f64; 2]) -> f64 {
    let [sc, ss, sgc, sgs] = mag.sums;
    m * (c * (sgc * b[1] - sgs * b[0]) - s * (ss * b[1] + sc * b[0]))
}

/// dQ/dθa (N m/rad). Since dφ_i/dθa = s_i and s_i² = 1, this is −m_net · B.
pub fn dforce(mag: &Magnetisation, m: f64, theta: f64, b: [f64; 2]) -> f64 {
    let n = net_moment(mag, m, theta);
    -(n[0] * b[0] + n[1] * b[1])
}

/// Full torque vector on each disk (N m), body frame, from a 3-D body-frame
/// field (T): τ_i = m_i × B with m_i in the sheet's plane. The z component
/// drives θa; the x and y components come from Bz alone (the moments lie in
/// the sheet) and tilt the facet out of the sheet about an in-plane axis,
/// the motion crawling needs.
pub fn disk_torques(mag: &Magnetisation, m: f64, theta: f64, b: [f64; 3]) -> [[f64; 3]; 4] {
    disk_moments(mag, m, theta).map(|[mx, my]| [my * b[2], -mx * b[2], mx * b[1] - my * b[0]])
}

#[cfg(test)]
mod tests {
    use super::*;

    const M: f64 = 0.0869;

    #[test]
    fn ys_reduces_to_4_m_by_cos() {
        let mag = Magnetisation::ys();
        for k in 0..=90 {
            let t = (k as f64).to_radians();
            for b in [[0.0, 0.024], [0.013, -0.02], [-0.03, 0.0]] {
                let q = generalised_force(&mag, M, t, b);
                let want = 4.0 * M * b[1] * t.cos();
                assert!((q - want).abs() < 1e-14, "{k}° {b:?}: {q} vs {want}");
            }
            let n = net_moment(&mag, M, t);
            assert!(n[0].abs() < 1e-15 && (n[1] - 4.0 * M * t.sin()).abs() < 1e-15);
        }
    }

    #[test]
    fn xs_reduces_to_4_m_bx_cos() {
        let mag = Magnetisation::xs();
        for k in 0..=90 {
            let t = (k as f64).to_radians();
            for b in [[0.024, 0.0], [0.013, -0.02], [0.0, 0.03]] {
                let q = generalised_force(&mag, M, t, b);
                let want = 4.0 * M * b[0] * t.cos();
                assert!((q - want).abs() < 1e-14, "{k}° {b:?}: {q} vs {want}");
            }
            let n = net_moment(&mag, M, t);
            assert!((n[0] - 4.0 * M * t.sin()).abs() < 1e-15 && n[1].abs() < 1e-15);
        }
    }

    #[test]
    fn force_is_the_derivative_of_the_magnetic_work() {
        // Q = d(m_net · B)/dθ for any arrangement, checked by finite differences.
        let mag = Magnetisation::from_deg([10.0, 200.0, -75.0, 33.0]);
        let b = [0.011, -0.017];
        let h = 1e-6;
        for k in 0..=18 {
            let t = (5.0 * k as f64).to_radians();
            let w = |t: f64| {
                let n = net_moment(&mag, M, t);
                n[0] * b[0] + n[1] * b[1]
            };
            let fd = (w(t + h) - w(t - h)) / (2.0 * h);
            assert!((generalised_force(&mag, M, t, b) - fd).abs() < 1e-9);
            let fd2 = (generalised_force(&mag, M, t + h, b) - generalised_force(&mag, M, t - h, b))
                / (2.0 * h);
            assert!((dforce(&mag, M, t, b) - fd2).abs() < 1e-9);
        }
    }

    #[test]
    fn torque_magnitude_is_m_b_sin_angle() {
        let mag = Magnetisation::from_deg([30.0, 0.0, 0.0, 0.0]);
        let tq = disk_torques(&mag, M, 0.0, [0.0, 0.02, 0.0]);
        // 60° between the moment (30°) and the field (+Y).
        assert!((tq[0][2] - M * 0.02 * 60f64.to_radians().sin()).abs() < 1e-15);
        // Bz alone gives no in-plane torque on any disk.
        let tz = disk_torques(&Magnetisation::ys(), M, 0.3, [0.0, 0.0, 0.01]);
        assert!(tz
            .iter()
            .all(|t| t[2] == 0.0 && (t[0] != 0.0 || t[1] != 0.0)));
    }
}
