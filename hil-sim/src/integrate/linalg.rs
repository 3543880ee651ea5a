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

/// An upper estimate of the spectral radius of `a` by Gelfand's formula,
/// ρ(A) = lim ‖A^k‖^(1/k), with rescaling so the powers cannot overflow.
pub fn spectral_radius<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    let norm = |m: &[[f64; N]; N]| {
        m.iter()
            .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0f64, f64::max)
    };
    let mut m = *a;
    let mut log_c = 0.0;
    for _ in 0..SQUARINGS {
        let n = norm(&m);
        if n == 0.0 || !n.is_finite() {
            return if n == 0.0 { 0.0 } else { f64::INFINITY };
        }
        log_c += n.ln();
        let mut sq = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..N {
                sq[i][j] = (0..N).map(|k| m[i][k] * m[k][j]).sum::<f64>() / (n * n);
            }
        }
        m = sq;
        log_c *= 2.0;
    }
    let n = norm(&m);
    if n == 0.0 {
        return 0.0;
    }
    ((log_c + n.ln()) / f64::from(1u32 << SQUARINGS)).exp()
}

/// `a + h k`, componentwise: a stage's state from its start and slope.
pub fn axpy<const N: usize>(a: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
    let mut o = *a;
    for i in 0..N {
        o[i] += h * k[i];
    }
    o
}
