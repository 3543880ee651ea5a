//! Sine evaluation from an integer phase, several ways.
//!
//! Every method takes the phase as a `u32` fraction of a turn (`0` is 0,
//! `1 << 31` is half a turn) and returns `sin(2 pi phase / 2^32)` as `f32`.
//! The methods trade speed for accuracy; their worst-case errors against an
//! `f64` reference and their costs are measured by `benches/sine.rs` and the
//! `sine_error` example, and tabulated in `docs/benchmarks/sine.md`.
//!
//! The budget is half an LSB of a 16-bit DAC over full scale, 7.6e-6 of full
//! scale ([`ERROR_BUDGET`]); it is applied to the unit sine, which is the
//! strict reading (full scale of a bipolar DAC spans twice the amplitude).
//! [`DEFAULT`] is the fastest method measured that meets it with margin.

/// Worst-case error allowed for the default method, as a fraction of the
/// amplitude: half an LSB of a 16-bit DAC (`0.5 / 65536`).
pub const ERROR_BUDGET: f32 = 0.5 / 65536.0;

/// A way to evaluate the sine of an integer phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// 256-interval full-wave table with linear interpolation (1 KiB).
    /// Fast, but its error (about 7.5e-5) is above the budget.
    Table256,
    /// 1024-interval full-wave table with linear interpolation (4 KiB).
    Table1024,
    /// Odd degree-5 minimax polynomial on a quarter wave. Above the budget.
    Poly5,
    /// Odd degree-7 minimax polynomial on a quarter wave.
    Poly7,
    /// `libm::sinf` of the quarter-wave-folded angle in radians.
    LibmSinf,
    /// `libm::sin` in `f64`, rounded to `f32`: the accuracy ceiling.
    LibmSin,
}

impl Method {
    /// Every method, in the order of the benchmark table.
    pub const ALL: [Method; 6] = [
        Method::Table256,
        Method::Table1024,
        Method::Poly5,
        Method::Poly7,
        Method::LibmSinf,
        Method::LibmSin,
    ];

    /// A short name for tables and benchmark ids.
    pub const fn name(self) -> &'static str {
        match self {
            Method::Table256 => "table256-lerp",
            Method::Table1024 => "table1024-lerp",
            Method::Poly5 => "poly5-minimax",
            Method::Poly7 => "poly7-minimax",
            Method::LibmSinf => "libm-sinf",
            Method::LibmSin => "libm-sin-f64",
        }
    }

    /// `sin(2 pi phase / 2^32)` by this method.
    #[inline]
    pub fn sin(self, phase: u32) -> f32 {
        match self {
            Method::Table256 => table256(phase),
            Method::Table1024 => table1024(phase),
            Method::Poly5 => poly5(phase),
            Method::Poly7 => poly7(phase),
            Method::LibmSinf => libm_sinf(phase),
            Method::LibmSin => libm_sin(phase),
        }
    }
}

/// The method the waveform engine uses. Chosen from the measurements in
/// `docs/benchmarks/sine.md`: the degree-7 polynomial meets the error budget with a
/// margin of ten (the 1024-entry table only by 1.6) and needs no table in
/// flash. It is not the cheapest: per 3-axis sample it takes 46
/// instructions on the Cortex-M4F against a table's 31, and 1804 against
/// 870 on the soft-float Cortex-M3 (instruction counts under QEMU, crate
/// `firmware/cycles`). On the host, criterion runs on a shared machine put
/// it between a table's time and twice that.
pub const DEFAULT: Method = Method::Poly7;

/// `sin(2 pi phase / 2^32)` by the [`DEFAULT`] method.
#[inline]
pub fn sin(phase: u32) -> f32 {
    poly7(phase)
}

// ---------------------------------------------------------------- tables

/// `sin(x)` in `f64` for `|x| <= pi`, usable in `const` context, by its
/// Taylor series. 30 terms leave a truncation error far below `f64`'s
/// rounding (the largest term at `x = pi` is about 5, so about one digit of
/// the 16 is lost to cancellation); only ever rounded to `f32` afterwards.
const fn const_sin(x: f64) -> f64 {
    let mut term = x;
    let mut sum = x;
    let mut n = 1u32;
    while n < 30 {
        let k = (2 * n) as f64;
        term = -term * x * x / (k * (k + 1.0));
        sum += term;
        n += 1;
    }
    sum
}

/// A full-wave table of `L` values: `L - 1` intervals (a power of two) and a
/// guard entry equal to the first, so interpolation never wraps.
// Evaluated at compile time only (the tables are constants, and a `const
// fn` has no iterators): an index out of bounds fails the build, never the
// firmware.
#[allow(clippy::indexing_slicing)]
const fn make_table<const L: usize>() -> [f32; L] {
    let mut t = [0f32; L];
    let intervals = (L - 1) as f64;
    let mut i = 0;
    while i < L {
        // Angles in (-pi, pi] keep the series in its accurate range.
        let turns = i as f64 / intervals;
        let turns = if turns > 0.5 { turns - 1.0 } else { turns };
        t[i] = const_sin(core::f64::consts::TAU * turns) as f32;
        i += 1;
    }
    t
}

static TABLE_256: [f32; 257] = make_table::<257>();
static TABLE_1024: [f32; 1025] = make_table::<1025>();

/// Linear interpolation in a table of `2^BITS` intervals.
#[inline]
fn lerp_table<const BITS: u32>(table: &[f32], phase: u32) -> f32 {
    let index = (phase >> (32 - BITS)) as usize;
    // The low bits, as a fraction of one interval.
    let frac = (phase << BITS) as f32 * (1.0 / 4_294_967_296.0);
    let y0 = table.get(index).copied().unwrap_or(0.0);
    let y1 = table.get(index + 1).copied().unwrap_or(0.0);
    y0 + (y1 - y0) * frac
}

fn table256(phase: u32) -> f32 {
    lerp_table::<8>(&TABLE_256, phase)
}

fn table1024(phase: u32) -> f32 {
    lerp_table::<10>(&TABLE_1024, phase)
}

// ------------------------------------------------------------ polynomials

/// Folds a phase into a quarter wave, exactly, in integer arithmetic:
/// returns `x` in turns with `|x| <= 1/4` and `sin(2 pi x)` equal to the
/// sine of the phase.
///
/// The arithmetic is in `i32`, not `i64`, because the Cortex-M4F's FPU
/// converts only 32-bit integers to `f32` (one `VCVT`): an `i64 as f32` is
/// a call into the soft-float library (`__aeabi_l2f`), which was most of
/// the cost of the polynomial methods on that core. The folded value is
/// within a quarter turn (`|p| <= 2^30`), so it always fits, and an integer
/// converts to the same `f32` whatever its width: the result is bit for bit
/// that of the `i64` formula (the tests check it).
#[inline]
fn fold_quarter(phase: u32) -> f32 {
    const QUARTER: i32 = 1 << 30;
    // The phase as a signed turn in [-1/2, 1/2).
    let p = phase as i32;
    // Beyond a quarter turn either way, sin(x) = sin(1/2 - x) for x > 0 and
    // sin(-1/2 - x) for x < 0. Both are `i32::MIN - p` modulo 2^32 (half a
    // turn is `i32::MIN` in 32 bits), and the true value is within a quarter
    // turn, so the wrapping subtraction gives it exactly.
    let p = if (-QUARTER..=QUARTER).contains(&p) {
        p
    } else {
        i32::MIN.wrapping_sub(p)
    };
    p as f32 * (1.0 / 4_294_967_296.0)
}

// Coefficients of x, x^3, ... approximating sin(2 pi x) on |x| <= 1/4 with
// the least maximum absolute error (Remez exchange in f64, equioscillating
// errors of 6.8e-5 and 5.9e-7).
const P5: [f32; 3] = [6.281_28, -41.095_24, 73.585_52];
const P7: [f32; 4] = [6.283_164, -41.337_143, 81.340_77, -70.993_43];

fn poly5(phase: u32) -> f32 {
    let x = fold_quarter(phase);
    let x2 = x * x;
    x * (P5[0] + x2 * (P5[1] + x2 * P5[2]))
}

fn poly7(phase: u32) -> f32 {
    let x = fold_quarter(phase);
    let x2 = x * x;
    x * (P7[0] + x2 * (P7[1] + x2 * (P7[2] + x2 * P7[3])))
}

// ------------------------------------------------------------------ libm

fn libm_sinf(phase: u32) -> f32 {
    libm::sinf(fold_quarter(phase) * core::f32::consts::TAU)
}

fn libm_sin(phase: u32) -> f32 {
    let turns = phase as i32 as f64 * (1.0 / 4_294_967_296.0);
    libm::sin(turns * core::f64::consts::TAU) as f32
}

/// Worst-case absolute error of `method` against an `f64` reference over
/// `samples` phases spread evenly over the turn (plus the quarter points),
/// with `reference(phase)` the exact sine in `f64`. Used by the tests and by
/// the `sine_error` example that fills the table in `docs/benchmarks/sine.md`.
pub fn worst_error(method: Method, samples: u32, reference: impl Fn(u32) -> f64) -> f64 {
    let step = (u32::MAX / samples.max(1)).max(1);
    let mut worst = 0f64;
    let mut phase = 0u32;
    let mut check = |p: u32| {
        let e = (method.sin(p) as f64 - reference(p)).abs();
        if e > worst {
            worst = e;
        }
    };
    for q in [0u32, 1 << 30, 1 << 31, 3 << 30, u32::MAX] {
        check(q);
    }
    loop {
        check(phase);
        match phase.checked_add(step) {
            Some(p) => phase = p,
            None => break,
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    fn exact(phase: u32) -> f64 {
        (core::f64::consts::TAU * phase as f64 / 4_294_967_296.0).sin()
    }

    #[test]
    fn const_table_matches_f64() {
        for (i, &v) in TABLE_1024.iter().enumerate() {
            let e = (core::f64::consts::TAU * i as f64 / 1024.0).sin();
            assert!((v as f64 - e).abs() < 1e-7, "entry {i}");
        }
    }

    #[test]
    fn quarter_points_are_exact_for_every_method() {
        for m in Method::ALL {
            assert_eq!(m.sin(0), 0.0, "{}", m.name());
            assert!((m.sin(1 << 30) - 1.0).abs() < 1e-4, "{}", m.name());
            assert!((m.sin(3 << 30) + 1.0).abs() < 1e-4, "{}", m.name());
        }
    }

    #[test]
    fn default_meets_the_budget_and_the_others_are_where_measured() {
        // 2^20 phases: the stride is prime to the table intervals' halves,
        // so the interpolation midpoints are sampled closely.
        let n = 1 << 20;
        let worst = |m| worst_error(m, n, exact);
        assert!(worst(DEFAULT) < ERROR_BUDGET as f64);
        assert!(worst(Method::Poly7) < 1e-6);
        assert!(worst(Method::Table1024) < ERROR_BUDGET as f64);
        assert!(worst(Method::LibmSinf) < 5e-7);
        assert!(worst(Method::LibmSin) < 1e-7);
        // The two cheap ones are above the budget: they are in the table to
        // show where the budget bites, not for use.
        assert!(worst(Method::Table256) > ERROR_BUDGET as f64);
        assert!(worst(Method::Poly5) > ERROR_BUDGET as f64);
    }

    /// The fold as it was first written, in `i64`: the reference the `i32`
    /// fold must match bit for bit.
    fn fold_quarter_i64(phase: u32) -> f32 {
        const QUARTER: i64 = 1 << 30;
        const HALF: i64 = 1 << 31;
        let p = phase as i32 as i64;
        let p = if p > QUARTER {
            HALF - p
        } else if p < -QUARTER {
            -HALF - p
        } else {
            p
        };
        p as f32 * (1.0 / 4_294_967_296.0)
    }

    fn assert_fold_matches(phase: u32) {
        assert_eq!(
            fold_quarter(phase).to_bits(),
            fold_quarter_i64(phase).to_bits(),
            "phase {phase:#010x}"
        );
    }

    #[test]
    fn i32_fold_matches_i64_fold_at_the_edges() {
        // Both sides of every eighth of a turn: the quarter points are where
        // the fold changes branch, the others where it does not.
        for k in 0..8u32 {
            let edge = k << 29;
            for d in 0..=4u32 {
                assert_fold_matches(edge.wrapping_add(d));
                assert_fold_matches(edge.wrapping_sub(d));
            }
        }
        for p in [
            0,
            1,
            i32::MAX as u32,
            i32::MIN as u32,
            u32::MAX - 1,
            u32::MAX,
        ] {
            assert_fold_matches(p);
        }
    }

    #[test]
    fn i32_fold_matches_i64_fold_over_the_turn() {
        // 2^20 phases with an odd stride, so every low bit pattern occurs and
        // f32's rounding of the folded value is exercised at all scales.
        let stride = 4093u32;
        let mut p = 7u32;
        for _ in 0..1u32 << 20 {
            assert_fold_matches(p);
            p = p.wrapping_add(stride);
        }
    }

    proptest::proptest! {
        #[test]
        fn i32_fold_matches_i64_fold_anywhere(phase: u32) {
            proptest::prop_assert_eq!(
                fold_quarter(phase).to_bits(),
                fold_quarter_i64(phase).to_bits()
            );
        }
    }

    #[test]
    fn sin_is_the_default_method() {
        for p in [0u32, 12345, 1 << 29, 0x9000_0000, u32::MAX] {
            assert_eq!(sin(p), DEFAULT.sin(p));
        }
    }
}
