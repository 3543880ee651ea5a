//! Bulirsch's general complete elliptic integral `cel`.
//!
//! ```text
//! cel(kc, p, a, b) = ∫₀^{π/2} (a cos²φ + b sin²φ) / ((cos²φ + p sin²φ) √(cos²φ + kc² sin²φ)) dφ
//! ```
//!
//! `K(k) = cel(kc, 1, 1, 1)`, `E(k) = cel(kc, 1, 1, kc²)` with `kc = √(1 - k²)`.
//! The evaluation is a sequence of Gauss (arithmetic-geometric mean)
//! transformations; with `a, b, p > 0` every step adds positive numbers, so
//! nothing cancels. The field of a loop needs integrands whose `a` and `b`
//! have opposite signs; [`cels_from_first_step`] lets the caller do the first
//! transformation in closed form (where the cancellation is exact algebra)
//! and hands the positive remainder to the same loop.

use core::f64::consts::FRAC_PI_2;

/// Convergence threshold of the AGM loop; the relative error is about its square.
const CA: f64 = 1e-9;

/// The state of the Gauss transformation after some steps.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Step {
    /// Complementary modulus of the next step.
    pub kc: f64,
    /// Running geometric-mean product.
    pub e: f64,
    /// Running arithmetic mean.
    pub em: f64,
    /// Transformed characteristic.
    pub p: f64,
    /// Transformed coefficient of cos².
    pub a: f64,
    /// Transformed coefficient of sin².
    pub b: f64,
}

/// Bulirsch's `cel(kc, p, a, b)` (see the module docs).
///
/// `kc = 0` (modulus 1) is the logarithmic singularity of `K`: the result is
/// infinite unless `a = b = 0`. Any `p ≠ 0` is accepted; `p < 0` gives the
/// Cauchy principal value.
pub fn cel(kc: f64, p: f64, a: f64, b: f64) -> f64 {
    if kc == 0.0 {
        return if a == 0.0 && b == 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let kc = kc.abs();
    let (mut p, mut a, mut b) = (p, a, b);
    if p > 0.0 {
        p = p.sqrt();
        b /= p;
    } else {
        // Principal value: move to an equivalent integral with positive p.
        let f = kc * kc;
        let q = 1.0 - f;
        let g = 1.0 - p;
        let f = f - p;
        let q = q * (b - a * p);
        p = (f / g).sqrt();
        a = (a - b) / g;
        b = -q / (g * g * p) + a * p;
    }
    gauss_loop(Step {
        kc,
        e: kc,
        em: 1.0,
        p,
        a,
        b,
    })
}

/// Finishes `cel`s whose first Gauss step (from `p = 1`) the caller did.
///
/// `kc0` is the original complementary modulus, and each `(a1, b1)` the
/// coefficients after the first step of one integral, that is `a1 = a + b`
/// and `b1 = 2 (b + a kc0)` computed without cancellation. The transformed
/// characteristic and mean are both `1 + kc0`. The modulus, characteristic
/// and means of the iteration do not depend on `a` and `b`, so integrals
/// sharing `kc0` share one iteration: a loop's radial and axial fields cost
/// one AGM, not two.
pub(crate) fn cels_from_first_step<const N: usize>(kc0: f64, ab1: [(f64, f64); N]) -> [f64; N] {
    let mut em = 1.0 + kc0;
    let mut p = 1.0 + kc0;
    let mut ab = ab1;
    if (1.0 - kc0).abs() > CA {
        let mut kc = 2.0 * kc0.sqrt();
        let mut e = kc * em;
        // Quadratic convergence: a handful of steps for any kc0 in (0, 1);
        // the bound only guards against a NaN input looping forever.
        for _ in 0..64 {
            for (a, b) in ab.iter_mut() {
                let f = *a;
                *a += *b / p;
                *b = 2.0 * (*b + f * e / p);
            }
            p += e / p;
            let g = em;
            em += kc;
            if (g - kc).abs() <= g * CA {
                break;
            }
            kc = 2.0 * e.sqrt();
            e = kc * em;
        }
    }
    ab.map(|(a, b)| FRAC_PI_2 * (b + a * em) / (em * (em + p)))
}

/// The AGM iteration of `cel`, from the top of a step.
fn gauss_loop(s: Step) -> f64 {
    let Step {
        mut kc,
        mut e,
        mut em,
        mut p,
        mut a,
        mut b,
    } = s;
    // As in `cels_from_first_step`: the bound only stops a NaN.
    for _ in 0..64 {
        let f = a;
        a += b / p;
        let g = e / p;
        b += f * g;
        b += b;
        p += g;
        let g = em;
        em += kc;
        if (g - kc).abs() <= g * CA {
            break;
        }
        kc = 2.0 * e.sqrt();
        e = kc * em;
    }
    FRAC_PI_2 * (b + a * em) / (em * (em + p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    /// K(m) and E(m) by the arithmetic-geometric mean, an algorithm
    /// independent of `cel`'s coefficients.
    fn k_e_agm(m: f64) -> (f64, f64) {
        let (mut a, mut g) = (1.0f64, (1.0 - m).sqrt());
        let mut c = m.sqrt();
        let mut sum = 0.5 * c * c;
        let mut pow2 = 0.5;
        for _ in 0..60 {
            if c.abs() < 1e-17 {
                break;
            }
            let an = 0.5 * (a + g);
            c = 0.5 * (a - g);
            g = (a * g).sqrt();
            a = an;
            pow2 *= 2.0;
            sum += pow2 * c * c;
        }
        let k = PI / (2.0 * a);
        (k, k * (1.0 - sum))
    }

    #[test]
    fn complete_integrals_of_first_and_second_kind() {
        for &m in &[0.0, 1e-12, 0.1, 0.5, 0.8, 0.99, 1.0 - 1e-10] {
            let kc = (1.0f64 - m).sqrt();
            let (k, e) = k_e_agm(m);
            let ck = cel(kc, 1.0, 1.0, 1.0);
            let ce = cel(kc, 1.0, 1.0, kc * kc);
            assert!((ck - k).abs() <= 1e-14 * k, "K({m}): {ck} vs {k}");
            assert!((ce - e).abs() <= 1e-14 * e, "E({m}): {ce} vs {e}");
        }
    }

    #[test]
    fn known_values() {
        // K(1/2) = Γ(1/4)² / (4 √π)
        let gamma_quarter = 3.625_609_908_221_908_f64;
        let k_half = gamma_quarter * gamma_quarter / (4.0 * PI.sqrt());
        let kc = 0.5f64.sqrt();
        assert!((cel(kc, 1.0, 1.0, 1.0) - k_half).abs() < 1e-14);
        // cel(kc, p, 1, 1) at kc = 1 is π / (2 √p).
        assert!((cel(1.0, 4.0, 1.0, 1.0) - PI / 4.0).abs() < 1e-15);
    }

    #[test]
    fn third_kind_against_quadrature() {
        // Midpoint rule on a smooth integrand over a quarter period is
        // spectrally accurate (the integrand is even and π-periodic).
        let quad = |kc: f64, p: f64, a: f64, b: f64| {
            let n = 400;
            let h = FRAC_PI_2 / n as f64;
            (0..n)
                .map(|i| {
                    let phi = (i as f64 + 0.5) * h;
                    let (s, c) = phi.sin_cos();
                    let (s2, c2) = (s * s, c * c);
                    (a * c2 + b * s2) / ((c2 + p * s2) * (c2 + kc * kc * s2).sqrt())
                })
                .sum::<f64>()
                * h
        };
        for &(kc, p, a, b) in &[
            (0.3, 2.0, 1.0, -0.5),
            (0.7, 0.5, 2.0, 3.0),
            (0.9, 1.7, -1.0, 1.0),
        ] {
            let want = quad(kc, p, a, b);
            let got = cel(kc, p, a, b);
            assert!(
                (got - want).abs() < 1e-13 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    #[test]
    fn first_step_entry_matches_full_evaluation() {
        for &kc in &[1e-6, 0.2, 0.6, 0.95, 1.0 - 1e-12] {
            let (a, b) = (1.3, 0.4);
            let full = cel(kc, 1.0, a, b);
            let other = cel(kc, 1.0, b, a);
            let [split, split_other] = cels_from_first_step(
                kc,
                [(a + b, 2.0 * (b + a * kc)), (a + b, 2.0 * (a + b * kc))],
            );
            assert!((full - split).abs() <= 1e-14 * full.abs(), "kc {kc}");
            assert!(
                (other - split_other).abs() <= 1e-14 * other.abs(),
                "kc {kc}"
            );
        }
    }

    #[test]
    fn modulus_one_is_singular() {
        assert!(cel(0.0, 1.0, 1.0, 1.0).is_infinite());
        assert_eq!(cel(0.0, 1.0, 0.0, 0.0), 0.0);
    }
}
