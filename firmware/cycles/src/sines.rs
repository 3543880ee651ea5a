//! The cost of one 3-axis sample for each sine method.
//!
//! A sample is what the waveform engine computes per tick when three axes
//! play sines: three phases a third of a turn apart, each advanced like a
//! DDS accumulator, and one sine of each. The cost of the loop around them
//! (phase advance, storing the three results) is measured the same way
//! with an identity in place of the sine and subtracted.

use core::hint::black_box;

use helmsman_firmware::sine::Method;

use crate::counter::Counter;

/// Samples in one run. With [`STEP`] the run covers one turn of each
/// phase, so data-dependent paths (soft float, libm's range reduction) are
/// weighted as a turn of a waveform weights them.
pub const SAMPLES: u32 = 4096;

/// Phase advance per sample: one turn over [`SAMPLES`], plus one so that
/// successive turns sample different phases.
const STEP: u32 = (1 << 20) + 1;

/// Per-sample costs of one method, in tenths of an instruction.
pub struct Cost {
    /// The loop with the three sines.
    pub with_loop: u64,
    /// The sines alone: `with_loop` less the empty loop's cost.
    pub sines: u64,
}

/// Runs `samples` 3-axis samples of `f`. Not inlined, so each method gets
/// a loop of its own and the measurement brackets only the call.
#[inline(never)]
fn run(f: impl Fn(u32) -> f32, samples: u32) {
    let mut p = [0u32, 0x5555_5555, 0xAAAA_AAAA];
    for _ in 0..samples {
        for q in p.iter_mut() {
            *q = q.wrapping_add(STEP);
        }
        // The phases are opaque to the optimiser and the results are
        // stored, so nothing is folded or dropped.
        let p = black_box(p);
        black_box([f(p[0]), f(p[1]), f(p[2])]);
    }
}

/// Counts per sample of `f`, in tenths of an instruction: runs of `2 S`
/// and `S` samples differ by `S` samples, whatever the fixed cost of a run.
fn per_sample(counter: &mut Counter, f: impl Fn(u32) -> f32 + Copy) -> u64 {
    let one = counter.counts(|| run(f, SAMPLES));
    let two = counter.counts(|| run(f, 2 * SAMPLES));
    let tenths = counter.tenths(two - one);
    (tenths + u64::from(SAMPLES) / 2) / u64::from(SAMPLES)
}

/// The empty loop's cost per sample, in tenths of an instruction: the
/// "sine" is a reinterpretation of the phase's bits, which costs nothing.
pub fn empty(counter: &mut Counter) -> u64 {
    per_sample(counter, f32::from_bits)
}

/// The cost of `method`, given the empty loop's `empty` (tenths).
pub fn cost(counter: &mut Counter, method: Method, empty: u64) -> Cost {
    // A closure per method, so that `Method::sin`'s match is resolved at
    // compile time as it is where the engine calls a fixed method.
    match method {
        Method::Table256 => cost_of(counter, |p| Method::Table256.sin(p), empty),
        Method::Table1024 => cost_of(counter, |p| Method::Table1024.sin(p), empty),
        Method::Poly5 => cost_of(counter, |p| Method::Poly5.sin(p), empty),
        Method::Poly7 => cost_of(counter, |p| Method::Poly7.sin(p), empty),
        Method::LibmSinf => cost_of(counter, |p| Method::LibmSinf.sin(p), empty),
        Method::LibmSin => cost_of(counter, |p| Method::LibmSin.sin(p), empty),
    }
}

/// The cost of any sine `f`, given the empty loop's `empty` (tenths).
pub fn cost_of(counter: &mut Counter, f: impl Fn(u32) -> f32 + Copy, empty: u64) -> Cost {
    let with_loop = per_sample(counter, f);
    Cost {
        with_loop,
        sines: with_loop.saturating_sub(empty),
    }
}
