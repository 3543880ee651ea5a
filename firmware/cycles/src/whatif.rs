//! A variant of the default method that is no longer in the firmware: the
//! degree-7 polynomial with the quarter-wave fold done in `i64`, as
//! `fold_quarter` first did it.
//!
//! The Cortex-M4F's FPU converts 32-bit integers to `f32` in one
//! instruction but has no 64-bit conversion, so an `i64 as f32` is a call
//! into the soft-float library (`__aeabi_l2f`) on both targets. The
//! firmware now folds in `i32`; the folded value always fits (|x| <=
//! 2^30), and an integer converts to the same `f32` whatever its width, so
//! this variant returns bit for bit what `Method::Poly7` returns
//! ([`matches_poly7`] checks it). It is kept to show what the 64-bit
//! conversion cost.

use helmsman_firmware::sine::Method;

/// The coefficients of `firmware/src/sine.rs`'s `P7` (private there).
const P7: [f32; 4] = [6.283_164, -41.337_143, 81.340_77, -70.993_43];

/// `sin(2 pi phase / 2^32)` as `Method::Poly7` computes it, with the fold
/// in `i64`.
#[inline(never)]
pub fn poly7_i64_fold(phase: u32) -> f32 {
    const QUARTER: i64 = 1 << 30;
    const HALF: i64 = 1 << 31;
    // The phase as a signed turn in [-1/2, 1/2).
    let p = phase as i32 as i64;
    let p = if p > QUARTER {
        HALF - p
    } else if p < -QUARTER {
        -HALF - p
    } else {
        p
    };
    let x = p as f32 * (1.0 / 4_294_967_296.0);
    let x2 = x * x;
    x * (P7[0] + x2 * (P7[1] + x2 * (P7[2] + x2 * P7[3])))
}

/// Whether [`poly7_i64_fold`] equals `Method::Poly7` bit for bit on
/// `2^16` phases spread over the turn and on both sides of each quarter
/// point, where the fold changes branch.
pub fn matches_poly7() -> bool {
    let same = |p: u32| poly7_i64_fold(p).to_bits() == Method::Poly7.sin(p).to_bits();
    let edges = [0u32, 1 << 30, 1 << 31, 3 << 30];
    let near_edges = edges
        .iter()
        .flat_map(|&e| [e.wrapping_sub(1), e, e.wrapping_add(1)]);
    let spread = (0..1u32 << 16).map(|i| i.wrapping_mul(65_537).wrapping_add(12_345));
    near_edges.chain([u32::MAX]).chain(spread).all(same)
}
