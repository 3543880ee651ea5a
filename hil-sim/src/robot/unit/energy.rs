//! The kirigami energy model of physics.md §2, equations (3)–(11), in forms
//! that stay exact and finite over the whole range of the tilt angle.
//!
//! The stated hinge energies divide by the bending radius, which is infinite
//! at θa = 0 (type I) and at θt = 0 (type II). Substituting the radius
//! gives exact closed forms without the division:
//!
//! - type I: R = Lc / (2θa), u_h = D / (2R²), so
//!   U_H1 = 2 θa R H u_h = θa H D / R = 2 D H θa² / Lc;
//! - type II: R_t = Lc / θt, so U_H2 = θt R_t H D / (2 R_t²) = D H θt² / (2 Lc),
//!   which is the stated (9).
//!
//! First and second derivatives are analytic (not finite differences) so the
//! stationary points, the switching fields and the implicit integrator's
//! Jacobian are exact.

use super::params::UnitParams;

/// The energy terms at one tilt angle (J). The three terms are per element,
/// as the study writes them; the total holds four of each.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Energy {
    /// Bending energy of one side beam, U_b (4).
    pub u_b: f64,
    /// Energy of one type I hinge (facet to facet), U_H1 (7).
    pub u_h1: f64,
    /// Energy of one type II hinge (beam to facet), U_H2 (9).
    pub u_h2: f64,
    /// U_total = 4 U_b + 4 U_H1 + 4 U_H2 (10, 11).
    pub total: f64,
}

/// Beam deflection δ0 = Lx (sin θa + cos θa − 1) and its first two
/// derivatives with respect to θa.
fn deflection(p: &UnitParams, theta: f64) -> (f64, f64, f64) {
    let (s, c) = theta.sin_cos();
    let d0 = p.lx_m * (s + c - 1.0);
    let d1 = p.lx_m * (c - s);
    let d2 = -p.lx_m * (s + c);
    (d0, d1, d2)
}

/// Beam end slope θe = arctan(k δ0 / Le) and its first two derivatives.
fn end_slope(p: &UnitParams, theta: f64) -> (f64, f64, f64) {
    let (d0, d1, d2) = deflection(p, theta);
    let a = p.theta_e_factor / p.le_m;
    let u = a * d0;
    let q = 1.0 + u * u;
    let e0 = u.atan();
    let e1 = a * d1 / q;
    let e2 = (a * d2 * q - 2.0 * u * a * a * d1 * d1) / (q * q);
    (e0, e1, e2)
}

/// Beam bending coefficient 3 E I / Le³, so that U_b = coefficient · δ0².
fn beam_coefficient(p: &UnitParams) -> f64 {
    3.0 * p.e_pa * p.beam_area_moment() / p.le_m.powi(3)
}

/// The energy terms at tilt angle `theta` (rad).
pub fn energy(p: &UnitParams, theta: f64) -> Energy {
    let (d0, _, _) = deflection(p, theta);
    let (te, _, _) = end_slope(p, theta);
    let dh = p.hinge_rigidity() * p.h_m;
    let u_b = beam_coefficient(p) * d0 * d0;
    let u_h1 = 2.0 * dh * theta * theta / p.lc_m;
    let tt = theta - te;
    let u_h2 = dh / (2.0 * p.lc_m) * tt * tt;
    Energy {
        u_b,
        u_h1,
        u_h2,
        total: 4.0 * (u_b + u_h1 + u_h2),
    }
}

/// The constants of the energy's slope and curvature, taken once from the
/// parameters: a caller that evaluates them many times (an integrator's
/// stages) keeps them rather than paying their divisions and powers each
/// time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// Lx (m).
    lx: f64,
    /// θe factor over Le (1/m).
    a: f64,
    /// 3 E I / Le³, the beam's bending coefficient.
    beam: f64,
    /// D H / Lc, the hinges' coefficient.
    dh_lc: f64,
}

impl Stiffness {
    /// The constants of `p`.
    pub fn of(p: &UnitParams) -> Stiffness {
        Stiffness {
            lx: p.lx_m,
            a: p.theta_e_factor / p.le_m,
            beam: beam_coefficient(p),
            dh_lc: p.hinge_rigidity() * p.h_m / p.lc_m,
        }
    }

    /// δ0 and its first two derivatives from sin θa and cos θa.
    fn deflection(&self, s: f64, c: f64) -> (f64, f64, f64) {
        (
            self.lx * (s + c - 1.0),
            self.lx * (c - s),
            -self.lx * (s + c),
        )
    }

    /// θe, θe' and the factors of θe'' (its numerator over q²) from δ0.
    fn end_slope(&self, (d0, d1, d2): (f64, f64, f64)) -> (f64, f64, f64) {
        let u = self.a * d0;
        let q = 1.0 + u * u;
        let e1 = self.a * d1 / q;
        let e2 = (self.a * d2 - 2.0 * u * self.a * d1 * e1) / q;
        (u.atan(), e1, e2)
    }

    /// dU_total/dθa (N m/rad) at θa with its sine and cosine.
    pub fn denergy(&self, theta: f64, s: f64, c: f64) -> f64 {
        let d = self.deflection(s, c);
        let u = self.a * d.0;
        let e1 = self.a * d.1 / (1.0 + u * u);
        self.slope(theta, d, u.atan(), e1)
    }

    /// dU_total/dθa and d²U_total/dθa² at θa with its sine and cosine.
    pub fn denergy_pair(&self, theta: f64, s: f64, c: f64) -> (f64, f64) {
        let d = self.deflection(s, c);
        let (te, te1, te2) = self.end_slope(d);
        let ub = 2.0 * self.beam * (d.1 * d.1 + d.0 * d.2);
        let uh1 = 4.0 * self.dh_lc;
        let uh2 = self.dh_lc * ((1.0 - te1) * (1.0 - te1) - (theta - te) * te2);
        (self.slope(theta, d, te, te1), 4.0 * (ub + uh1 + uh2))
    }

    fn slope(&self, theta: f64, (d0, d1, _): (f64, f64, f64), te: f64, te1: f64) -> f64 {
        let ub = 2.0 * self.beam * d0 * d1;
        let uh1 = 4.0 * self.dh_lc * theta;
        let uh2 = self.dh_lc * (theta - te) * (1.0 - te1);
        4.0 * (ub + uh1 + uh2)
    }
}

/// dU_total/dθa (N m/rad), analytic.
pub fn denergy(p: &UnitParams, theta: f64) -> f64 {
    let (s, c) = theta.sin_cos();
    Stiffness::of(p).denergy(theta, s, c)
}

/// d²U_total/dθa² (N m/rad²), analytic.
pub fn d2energy(p: &UnitParams, theta: f64) -> f64 {
    let (s, c) = theta.sin_cos();
    Stiffness::of(p).denergy_pair(theta, s, c).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// The stated equations evaluated literally, with the divisions by the
    /// bending radii, where they are defined.
    fn literal(p: &UnitParams, t: f64) -> Energy {
        let i = p.h_m * p.beam_width_m.powi(3) / 12.0;
        let d0 = p.lx_m * (t.sin() + t.cos() - 1.0);
        let u_b = 3.0 * p.e_pa * i * d0 * d0 / p.le_m.powi(3);
        let d = p.e_pa * p.lt_m.powi(3) / (12.0 * (1.0 - p.nu * p.nu));
        let r = p.lc_m / (2.0 * t);
        let uh = d / (2.0 * r * r);
        let u_h1 = 2.0 * t * r * p.h_m * uh;
        let te = (3.0 * d0 / p.le_m).atan();
        let u_h2 = d * p.h_m / (2.0 * p.lc_m) * (t - te).powi(2);
        Energy {
            u_b,
            u_h1,
            u_h2,
            total: 4.0 * (u_b + u_h1 + u_h2),
        }
    }

    #[test]
    fn terms_match_the_stated_equations() {
        let p = UnitParams::default();
        for k in 1..90 {
            let t = (k as f64).to_radians();
            let a = energy(&p, t);
            let b = literal(&p, t);
            for (x, y) in [
                (a.u_b, b.u_b),
                (a.u_h1, b.u_h1),
                (a.u_h2, b.u_h2),
                (a.total, b.total),
            ] {
                assert!(
                    (x - y).abs() <= 1e-12 * y.abs().max(1e-12),
                    "{k}°: {x} vs {y}"
                );
            }
        }
    }

    #[test]
    fn study_values_by_hand_at_45_degrees() {
        // Independent arithmetic at θ = 45° with E = 1 MPa.
        let p = UnitParams::with_modulus(1e6);
        let t = 45f64.to_radians();
        let d0 = 14.6e-3 * (2f64.sqrt() - 1.0);
        let ub = 3.0 * 1e6 * (6e-3 * 64e-9 / 12.0) * d0 * d0 / 3.375e-6;
        let e = energy(&p, t);
        assert!((e.u_b - ub).abs() < 1e-12 * ub);
        let d = 1e6 * 1.25e-10 / (12.0 * (1.0 - 0.38 * 0.38));
        let uh1 = 2.0 * d * 6e-3 * t * t / 0.5e-3;
        assert!((e.u_h1 - uh1).abs() < 1e-12 * uh1);
    }

    #[test]
    fn finite_and_exact_at_the_ends() {
        let p = UnitParams::default();
        let e0 = energy(&p, 0.0);
        assert_eq!(e0.total, 0.0);
        assert_eq!(denergy(&p, 0.0), 0.0);
        assert!(d2energy(&p, 0.0) > 0.0);
        let e90 = energy(&p, FRAC_PI_2);
        assert!(e90.total.is_finite() && e90.total > 0.0);
        // At 90° the beam is straight again: δ0 = 0 up to rounding.
        assert!(e90.u_b < 1e-12 * e90.total);
        assert!(denergy(&p, FRAC_PI_2).is_finite());
        assert!(d2energy(&p, FRAC_PI_2).is_finite());
    }

    #[test]
    fn finite_over_the_study_sweeps() {
        for lc in [0.1e-3, 0.7e-3] {
            for lt in [0.3e-3, 1.5e-3] {
                let p = UnitParams {
                    lc_m: lc,
                    lt_m: lt,
                    ..UnitParams::default()
                };
                for k in 0..=900 {
                    let t = (k as f64 * 0.1).to_radians();
                    assert!(energy(&p, t).total.is_finite());
                    assert!(denergy(&p, t).is_finite());
                    assert!(d2energy(&p, t).is_finite());
                }
            }
        }
    }

    #[test]
    fn derivatives_agree_with_finite_differences() {
        let p = UnitParams::default();
        let h = 1e-6;
        for k in 0..=90 {
            let t = (k as f64).to_radians();
            let fd1 = (energy(&p, t + h).total - energy(&p, t - h).total) / (2.0 * h);
            let fd2 = (denergy(&p, t + h) - denergy(&p, t - h)) / (2.0 * h);
            let scale = d2energy(&p, 0.0);
            assert!((denergy(&p, t) - fd1).abs() < 1e-7 * scale, "{k}°");
            assert!((d2energy(&p, t) - fd2).abs() < 1e-7 * scale, "{k}°");
        }
    }

    #[test]
    fn energy_scales_with_modulus() {
        let a = UnitParams::with_modulus(1e6);
        let b = UnitParams::with_modulus(3e6);
        let t = 0.7;
        assert!((energy(&b, t).total - 3.0 * energy(&a, t).total).abs() < 1e-12);
    }
}
