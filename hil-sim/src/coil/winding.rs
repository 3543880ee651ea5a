//! Electrical values of a circular Helmholtz pair from its winding: the
//! resistance of the copper and the inductance of the two coils in series.
//!
//! These are the estimates a coil designer uses; the default rig derives its
//! `R` and `L` from them instead of quoting numbers.

use core::f64::consts::PI;

use super::cel::cel;
use super::MU0;

/// Resistivity of annealed copper at 20 °C (IACS), ohm m.
pub const COPPER_RESISTIVITY_OHM_M: f64 = 1.7241e-8;

/// Geometric mean distance of a square cross-section from itself, as a
/// fraction of its side (Maxwell: `ln g = ln s - 25/12 + ...`, g ≈ 0.44705 s).
const SQUARE_GMD: f64 = 0.447_049;

/// A winding of round copper wire laid in a square cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Winding {
    /// Turns per coil.
    pub turns: u32,
    /// Diameter of the bare copper, m.
    pub copper_diameter_m: f64,
    /// Centre-to-centre distance of neighbouring turns (copper plus
    /// enamel plus packing), m.
    pub pitch_m: f64,
}

impl Winding {
    /// Side of the square cross-section the turns fill, m.
    pub fn section_side_m(&self) -> f64 {
        self.pitch_m * f64::from(self.turns).sqrt()
    }

    /// Resistance of one circular coil of mean radius `radius_m`, ohm.
    pub fn coil_resistance_ohm(&self, radius_m: f64) -> f64 {
        let area = PI * self.copper_diameter_m * self.copper_diameter_m / 4.0;
        let length = f64::from(self.turns) * 2.0 * PI * radius_m;
        COPPER_RESISTIVITY_OHM_M * length / area
    }

    /// Self-inductance of one circular coil of mean radius `radius_m`, H.
    ///
    /// Maxwell's formula for a coil whose cross-section is small against its
    /// radius: `L = μ0 n² a (ln(8a/g) - 2)`, with `g` the geometric mean
    /// distance of the cross-section. Within about 1 % for a section side
    /// under a fifth of the radius.
    pub fn coil_self_inductance_h(&self, radius_m: f64) -> f64 {
        let n = f64::from(self.turns);
        let g = SQUARE_GMD * self.section_side_m();
        MU0 * n * n * radius_m * ((8.0 * radius_m / g).ln() - 2.0)
    }

    /// Resistance of a pair of these coils in series, ohm.
    pub fn pair_resistance_ohm(&self, radius_m: f64) -> f64 {
        2.0 * self.coil_resistance_ohm(radius_m)
    }

    /// Inductance of a pair of these coils at `spacing_m`, in series aiding:
    /// `2 L_self + 2 M`, H.
    pub fn pair_inductance_h(&self, radius_m: f64, spacing_m: f64) -> f64 {
        let n = f64::from(self.turns);
        2.0 * self.coil_self_inductance_h(radius_m)
            + 2.0 * n * n * coaxial_mutual_inductance_h(radius_m, radius_m, spacing_m)
    }
}

/// Mutual inductance of two coaxial circular filaments of radii `a_m` and
/// `b_m` at axial distance `distance_m` (Maxwell), H:
/// `M = μ0 √(ab) [(2/k - k) K(k) - (2/k) E(k)]`, `k² = 4ab / ((a + b)² + d²)`.
pub fn coaxial_mutual_inductance_h(a_m: f64, b_m: f64, distance_m: f64) -> f64 {
    let (a, b) = (a_m, b_m);
    let k2 = 4.0 * a * b / ((a + b) * (a + b) + distance_m * distance_m);
    let k = k2.sqrt();
    let kc = (1.0 - k2).sqrt();
    let big_k = cel(kc, 1.0, 1.0, 1.0);
    let big_e = cel(kc, 1.0, 1.0, kc * kc);
    MU0 * (a * b).sqrt() * ((2.0 / k - k) * big_k - 2.0 / k * big_e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutual_inductance_against_neumann_quadrature() {
        // Neumann: M = μ0 a² / 2 ∫₀^{2π} cos φ / √(2a²(1 - cos φ) + d²) dφ;
        // the periodic trapezoid rule converges exponentially.
        let (a, d) = (0.1, 0.1);
        let n = 2000;
        let h = 2.0 * PI / n as f64;
        let s: f64 = (0..n)
            .map(|i| {
                let phi = i as f64 * h;
                phi.cos() / (2.0 * a * a * (1.0 - phi.cos()) + d * d).sqrt()
            })
            .sum();
        let want = MU0 * a * a / 2.0 * s * h;
        let got = coaxial_mutual_inductance_h(a, a, d);
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    #[test]
    fn self_inductance_against_a_sum_over_filaments() {
        // Split the square section into m x m cells, each a filament carrying
        // n/m² turns: L = Σ M_ij, with the cells' own terms from the same
        // formula (exact enough for cells of side c/m). Maxwell's one-term
        // formula for the whole section must agree to about 1 %.
        let w = Winding {
            turns: 196,
            copper_diameter_m: 2.5e-3,
            pitch_m: 2.7e-3,
        };
        let a = 0.135;
        let c = w.section_side_m();
        let m = 12;
        let h = c / m as f64;
        let cell = |i: usize| (i as f64 + 0.5) * h - c / 2.0;
        let mut sum = 0.0;
        for i1 in 0..m {
            for j1 in 0..m {
                for i2 in 0..m {
                    for j2 in 0..m {
                        let (r1, z1) = (a + cell(i1), cell(j1));
                        let (r2, z2) = (a + cell(i2), cell(j2));
                        sum += if (i1, j1) == (i2, j2) {
                            MU0 * r1 * ((8.0 * r1 / (SQUARE_GMD * h)).ln() - 2.0)
                        } else {
                            coaxial_mutual_inductance_h(r1, r2, z1 - z2)
                        };
                    }
                }
            }
        }
        let n = f64::from(w.turns);
        let per_turn2 = (n / (m * m) as f64).powi(2);
        let want = sum * per_turn2;
        let got = w.coil_self_inductance_h(a);
        assert!((got - want).abs() < 0.015 * want, "{got} vs {want}");
    }

    #[test]
    fn representative_pair_of_the_physics_brief() {
        // physics.md §1: a 10 cm pair giving 20 mT at 10 A has ~33 mH and
        // ~2.4 ohm. That field needs n = B a / (0.7155 μ0 I) = 222 turns;
        // 1.6 mm copper in a 1.75 mm pitch gives the quoted values.
        let w = Winding {
            turns: 222,
            copper_diameter_m: 1.6e-3,
            pitch_m: 1.75e-3,
        };
        let r = w.pair_resistance_ohm(0.1);
        let l = w.pair_inductance_h(0.1, 0.1);
        assert!((r - 2.4).abs() < 0.15, "R {r}");
        assert!((l - 0.033).abs() < 0.003, "L {l}");
    }
}
