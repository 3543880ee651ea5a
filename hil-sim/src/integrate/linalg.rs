//! Dense linear algebra for the small systems the integrators meet.

/// Solves A x = b by Gaussian elimination with partial pivoting; None when A
/// is singular to working precision.
pub fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    let scale = a
        .iter()
        .flat_map(|r| r.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return None;
    }
    for k in 0..N {
        let p = (k..N).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k].abs() <= 1e-14 * scale {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        let (top, rest) = a.split_at_mut(k + 1);
        let pivot = &top[k];
        for (i, row) in rest.iter_mut().enumerate() {
            let f = row[k] / pivot[k];
            for (r, pv) in row[k..].iter_mut().zip(&pivot[k..]) {
                *r -= f * pv;
            }
            b[k + 1 + i] -= f * b[k];
        }
    }
    let mut x = [0.0; N];
    for k in (0..N).rev() {
        let s: f64 = (k + 1..N).map(|j| a[k][j] * x[j]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    Some(x)
}

/// Number of squarings in [`spectral_radius`]: the estimate is
/// ‖A^(2^k)‖^(1/2^k) with k = 6, which overestimates ρ(A) by at most the
/// 64th root of A's eigenvector condition number (a few per cent for the
/// badly scaled Jacobians of these models) and never underestimates it.
const SQUARINGS: u32 = 6;

/// The spectral radius of `a`: exact (to rounding) for a 2×2 matrix, the
/// tilt angle's Jacobian, from its eigenvalues; for larger matrices an
/// upper estimate by Gelfand's formula, ρ(A) = lim ‖A^k‖^(1/k), with
/// rescaling so the powers cannot overflow.
///
/// Each power is rescaled by a power of two near its norm, which is exact,
/// so the scale is kept as a binary exponent and one logarithm at the end
/// takes the root (a logarithm per squaring made this the costliest part of
/// an RK4 step of the tilt angle). Norms outside the range where that
/// scaling is exact fall back to dividing by the norm.
pub fn spectral_radius<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    if N == 2 {
        return spectral_radius_2x2([[a[0][0], a[0][1]], [a[1][0], a[1][1]]]);
    }
    let norm = |m: &[[f64; N]; N]| {
        m.iter()
            .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0f64, f64::max)
    };
    let mut m = *a;
    // log2 of the scale taken out of m so far (m · 2^log2_c = A^(2^k)), and
    // the natural logarithm of any part not a power of two.
    let mut log2_c = 0i64;
    let mut ln_c = 0.0;
    for _ in 0..SQUARINGS {
        let n = norm(&m);
        if n == 0.0 || !n.is_finite() {
            return if n == 0.0 { 0.0 } else { f64::INFINITY };
        }
        let biased = ((n.to_bits() >> 52) & 0x7ff) as i64;
        let inv = if (1..2046).contains(&biased) {
            // 2^-(e) for n = f · 2^e, 1 <= f < 2.
            log2_c += biased - 1023;
            f64::from_bits(((2046 - biased) as u64) << 52)
        } else {
            ln_c += n.ln();
            1.0 / n
        };
        let mut sq = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                sq[i][j] = (0..N)
                    .map(|k| (m[i][k] * inv) * (m[k][j] * inv))
                    .sum::<f64>();
            }
        }
        m = sq;
        log2_c *= 2;
        ln_c *= 2.0;
    }
    let n = norm(&m);
    if n == 0.0 {
        return 0.0;
    }
    let ln = log2_c as f64 * std::f64::consts::LN_2 + ln_c + n.ln();
    (ln / f64::from(1u32 << SQUARINGS)).exp()
}

/// The spectral radius of a real 2×2 matrix from its eigenvalues α ± √d,
/// α = (p + s)/2, d = ((p − s)/2)² + q r, in forms that do not cancel:
/// |α| + √d for a real pair and √(α² − d) (the determinant's root) for a
/// complex one. Infinite where an entry is not finite.
fn spectral_radius_2x2([[p, q], [r, s]]: [[f64; 2]; 2]) -> f64 {
    let alpha = 0.5 * (p + s);
    let half = 0.5 * (p - s);
    let d = half * half + q * r;
    let rho = if d >= 0.0 {
        alpha.abs() + d.sqrt()
    } else {
        (alpha * alpha - d).sqrt()
    };
    if rho.is_finite() {
        rho
    } else {
        f64::INFINITY
    }
}

/// `x` as `(f, e)` with `x = f · 2^e`, `1 <= f < 2`, for a positive normal
/// `x`; `None` otherwise.
fn split(x: f64) -> Option<(f64, i64)> {
    let biased = ((x.to_bits() >> 52) & 0x7ff) as i64;
    if x.is_nan() || x <= 0.0 || biased == 0 || biased == 0x7ff {
        return None;
    }
    let f = f64::from_bits((x.to_bits() & ((1u64 << 52) - 1)) | (1023u64 << 52));
    Some((f, biased - 1023))
}

/// Whether [`spectral_radius`]'s estimate of `a` is certainly at most
/// `bound` (with a relative margin of 1e-9 for rounding), decided without a
/// logarithm and usually in fewer squarings: ‖A^(2k)‖ ≤ ‖A^k‖², so each
/// power's root ‖A^(2^k)‖^(1/2^k) bounds the estimate from above, and the
/// first of them below `bound` settles it. A 2×2 matrix's radius is exact
/// and taken directly. `false` means "not certainly"; the caller then takes
/// the estimate itself.
pub fn spectral_radius_at_most<const N: usize>(a: &[[f64; N]; N], bound: f64) -> bool {
    const MARGIN: f64 = 1.0 - 1e-9;
    if N == 2 {
        return spectral_radius(a) <= bound * MARGIN;
    }
    let norm = |m: &[[f64; N]; N]| {
        m.iter()
            .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0f64, f64::max)
    };
    // bound^(2^k) = l · 2^le, and A^(2^k) = m · 2^e.
    let Some((mut l, mut le)) = split(bound) else {
        return false;
    };
    let (mut m, mut e) = (*a, 0i64);
    for k in 0..=SQUARINGS {
        let n = norm(&m);
        if n == 0.0 {
            return true;
        }
        let Some((nf, ne)) = split(n) else {
            return false;
        };
        // ‖A^(2^k)‖ = nf · 2^(ne + e) against l · 2^le.
        let de = ne + e - le;
        if de <= -2 || (de < 2 && nf * f64::from(1u32 << (de + 1) as u32) * 0.5 <= l * MARGIN) {
            return true;
        }
        if k == SQUARINGS || !(-1000..1000).contains(&ne) {
            return false;
        }
        let inv = f64::from_bits(((1023 - ne) as u64) << 52);
        let mut sq = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                sq[i][j] = (0..N)
                    .map(|q| (m[i][q] * inv) * (m[q][j] * inv))
                    .sum::<f64>();
            }
        }
        m = sq;
        e = 2 * (e + ne);
        let Some((lf, lx)) = split(l * l) else {
            return false;
        };
        (l, le) = (lf, 2 * le + lx);
    }
    false
}

/// `a + h k`, componentwise: a stage's state from its start and slope.
pub fn axpy<const N: usize>(a: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
    let mut o = *a;
    for i in 0..N {
        o[i] += h * k[i];
    }
    o
}
