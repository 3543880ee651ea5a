//! Field of one circular filament loop, by complete elliptic integrals.
//!
//! The textbook form
//! `B_z ∝ K + (a² - r² - z²)/((a - r)² + z²) E`,
//! `B_r ∝ (z/r) [-K + (a² + r² + z²)/((a - r)² + z²) E]`
//! subtracts nearly equal numbers near the axis (`B_r` is `0/0` there) and
//! far away (both brackets vanish like `k²`). Here each bracket is written
//! as one Bulirsch integral `cel(kc, 1, A, B)` and the first Gauss step is
//! done by hand, where the cancellation is exact algebra (for instance
//! `1 - kc² = k²`); every later step adds positive numbers. The `1/r` of
//! `B_r` cancels analytically, so the axis and its neighbourhood need no
//! special case.

use super::cel::cels_from_first_step;
use super::MU0;

/// Field in tesla of a loop of radius `radius_m` carrying `current_a`.
///
/// The loop lies in the plane `z = 0` of its own frame, centred on the
/// origin; positive current circulates counter-clockwise seen from `+z`, so
/// the field at the centre points along `+z`. `point_m` is in the loop's
/// frame. Returns `(B_r, B_z)` with `r = √(x² + y²)`: the radial component
/// points away from the axis.
///
/// Exactly on the filament the field of a line current is infinite; there
/// this returns `(0, 0)` (a real winding has a finite cross-section, and
/// the rig's windings are outside the workspace).
pub fn field_rz(radius_m: f64, current_a: f64, r_m: f64, z_m: f64) -> (f64, f64) {
    // Dimensionless: lengths in units of the radius.
    let rho = r_m.abs() / radius_m;
    let zeta = z_m / radius_m;
    let one_m = 1.0 - rho;
    let one_p = 1.0 + rho;
    let alpha2 = one_m * one_m + zeta * zeta;
    if alpha2 == 0.0 {
        return (0.0, 0.0);
    }
    let beta2 = one_p * one_p + zeta * zeta;
    let alpha = alpha2.sqrt();
    let beta = beta2.sqrt();
    let kc = alpha / beta;
    let k2 = 4.0 * rho / beta2;

    // B_r bracket / r: cel(kc, 1, 1, -kc²); first step a1 = 1 - kc² = k²,
    // b1 = 2 kc (1 - kc) = 2 kc k² / (1 + kc).
    let ab_r = (k2, 2.0 * kc * k2 / (1.0 + kc));

    // B_z bracket: cel(kc, 1, 1 - ρ, (1 + ρ) kc²); first step
    // a1 = 2 (1 - ρ² + ζ²) / β², b1 = 2 kc N / β with
    // N = (1 + ρ) α + (1 - ρ) β. For ρ > 1 the two terms of N nearly cancel;
    // N = 4 ρ ζ² / ((1 + ρ) α + (ρ - 1) β) is the same number without it.
    let a1 = 2.0 * (one_m * one_p + zeta * zeta) / beta2;
    let n = if rho <= 1.0 {
        one_p * alpha + one_m * beta
    } else {
        4.0 * rho * zeta * zeta / (one_p * alpha - one_m * beta)
    };
    let ab_z = (a1, 2.0 * kc * n / beta);
    let [f_r, f_z] = cels_from_first_step(kc, [ab_r, ab_z]);

    // B = 2 C / (β α²) [ζ F_r, F_z] with C = μ0 I / (2π a).
    let c = MU0 * current_a / (core::f64::consts::PI * radius_m);
    let scale = c / (beta * alpha2);
    (scale * zeta * f_r, scale * f_z)
}

/// Field in tesla of the loop at a point in its frame (`[x, y, z]`, metres).
///
/// See [`field_rz`] for the frame and sign conventions.
pub fn field_xyz(radius_m: f64, current_a: f64, point_m: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = point_m;
    let r = x.hypot(y);
    let (br, bz) = field_rz(radius_m, current_a, r, z);
    if r == 0.0 {
        return [0.0, 0.0, bz];
    }
    [br * x / r, br * y / r, bz]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coil::cel::cel;
    use core::f64::consts::PI;

    /// The textbook K/E form, accurate where nothing cancels.
    fn textbook(a: f64, i: f64, r: f64, z: f64) -> (f64, f64) {
        let m = 4.0 * a * r / ((a + r).powi(2) + z * z);
        let kc = (1.0 - m).sqrt();
        let k = cel(kc, 1.0, 1.0, 1.0);
        let e = cel(kc, 1.0, 1.0, kc * kc);
        let d2 = (a - r).powi(2) + z * z;
        let c = MU0 * i / (2.0 * PI * ((a + r).powi(2) + z * z).sqrt());
        let bz = c * (k + (a * a - r * r - z * z) / d2 * e);
        let br = c * z / r * (-k + (a * a + r * r + z * z) / d2 * e);
        (br, bz)
    }

    #[test]
    fn matches_textbook_form_where_it_is_accurate() {
        for &(r, z) in &[(0.3, 0.2), (0.9, -0.4), (1.5, 0.5), (0.5, 1.0)] {
            let (br, bz) = field_rz(1.0, 1.0, r, z);
            let (tr, tz) = textbook(1.0, 1.0, r, z);
            let scale = tr.hypot(tz);
            assert!((br - tr).abs() < 1e-13 * scale, "B_r at ({r},{z})");
            assert!((bz - tz).abs() < 1e-13 * scale, "B_z at ({r},{z})");
        }
    }

    #[test]
    fn on_axis_is_the_closed_form() {
        let a = 0.1;
        for &z in &[0.0, 0.01, -0.05, 0.3, 10.0, 1e4] {
            let (br, bz) = field_rz(a, 2.0, 0.0, z);
            let want = MU0 * 2.0 * a * a / (2.0 * (a * a + z * z).powf(1.5));
            assert_eq!(br, 0.0);
            assert!((bz - want).abs() <= 1e-14 * want, "z {z}: {bz} vs {want}");
        }
    }

    #[test]
    fn near_axis_radial_field_follows_the_divergence_condition() {
        // div B = 0 and curl B = 0 give the near-axis expansion from the
        // on-axis field: B_r = -(r/2) dB_z/dz to O(r³).
        let a = 0.1;
        for &z in &[0.0, 0.02, -0.07, 0.5] {
            let bz_axis = |z: f64| MU0 * a * a / (2.0 * (a * a + z * z).powf(1.5));
            let dbz = -3.0 * MU0 * a * a * z / (2.0 * (a * a + z * z).powf(2.5));
            for &r in &[1e-12, 1e-9, 1e-6] {
                let (br, bz) = field_rz(a, 1.0, r, z);
                let want = -0.5 * r * dbz;
                assert!(br.is_finite() && bz.is_finite());
                // B_z = B_z(0) - (r²/4) d²B_z/dz², to O(r⁴).
                let s = a * a + z * z;
                let d2bz = MU0 * a * a / 2.0 * (15.0 * z * z / s.powf(3.5) - 3.0 / s.powf(2.5));
                let want_z = bz_axis(z) - 0.25 * r * r * d2bz;
                assert!((bz - want_z).abs() <= 1e-13 * want_z, "r {r} z {z}");
                if z == 0.0 {
                    assert_eq!(br, 0.0);
                } else {
                    // Relative accuracy of the tiny radial component itself.
                    assert!(
                        (br - want).abs() <= 1e-9 * want.abs(),
                        "r {r} z {z}: {br} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn far_field_is_a_dipole() {
        // Far away the loop is a dipole m = I π a²; the correction is O((a/d)²).
        let (a, i) = (0.1, 1.0);
        let m = i * PI * a * a;
        for &d in &[1e3, 1e6] {
            for &(sr, sz) in &[(1.0, 0.0), (0.6, 0.8), (0.0, 1.0)] {
                let (r, z) = (d * sr, d * sz);
                let (br, bz) = field_rz(a, i, r, z);
                // Dipole along z: B = μ0 m/(4π d³) [3 (m̂·r̂) r̂ - m̂].
                let k = MU0 * m / (4.0 * PI * d * d * d);
                let (wr, wz) = (k * 3.0 * sz * sr, k * (3.0 * sz * sz - 1.0));
                let scale = k;
                assert!((br - wr).abs() <= 1e-6 * scale, "B_r at d {d}");
                assert!((bz - wz).abs() <= 1e-6 * scale, "B_z at d {d}");
            }
        }
    }

    #[test]
    fn on_the_wire_is_zero_not_nan() {
        assert_eq!(field_rz(0.1, 1.0, 0.1, 0.0), (0.0, 0.0));
        let (br, bz) = field_rz(0.1, 1.0, 0.1 + 1e-9, 0.0);
        assert!(br.is_finite() && bz.is_finite());
    }
}
