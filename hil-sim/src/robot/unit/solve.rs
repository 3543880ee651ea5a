//! Small one-dimensional solvers for the energy landscape: a root by
//! bisection and a maximum by golden-section search, both on brackets found
//! on a grid. Bisection and golden section need no derivative beyond the
//! function itself and cannot leave their bracket.

/// A root of `f` in `[a, b]`, where `f(a)` and `f(b)` differ in sign (or one
/// is zero), to the resolution of f64.
pub fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let mut fa = f(a);
    if fa == 0.0 {
        return a;
    }
    if f(b) == 0.0 {
        return b;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if (fm < 0.0) == (fa < 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The argument and value of the largest `f` on `[a, b]`: the best of `n`
/// grid intervals, refined by golden section around it.
pub fn maximise(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> (f64, f64) {
    let h = (b - a) / n as f64;
    let mut best = (a, f(a));
    for i in 1..=n {
        let x = if i == n { b } else { a + h * i as f64 };
        let v = f(x);
        if v > best.1 {
            best = (x, v);
        }
    }
    let (mut lo, mut hi) = ((best.0 - h).max(a), (best.0 + h).min(b));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..100 {
        if hi - lo <= 1e-13 * (1.0 + hi.abs()) {
            break;
        }
        if f1 < f2 {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        } else {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        }
    }
    let x = 0.5 * (lo + hi);
    let v = f(x);
    if v >= best.1 {
        (x, v)
    } else {
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisect_finds_a_root() {
        let r = bisect(|x| x * x - 2.0, 0.0, 2.0);
        assert!((r - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn maximise_refines_beyond_the_grid() {
        let (x, v) = maximise(|x| -(x - 0.123_456_789).powi(2), 0.0, 1.0, 10);
        assert!((x - 0.123_456_789).abs() < 1e-7);
        assert!(v <= 0.0 && v > -1e-14);
        // A maximum at the bracket's end is found there.
        let (x, _) = maximise(|x| x, 0.0, 1.0, 10);
        assert_eq!(x, 1.0);
    }
}
