//! Instruction counting with SysTick under QEMU's `-icount`.
//!
//! With `-icount shift=0` QEMU advances virtual time by a fixed step per
//! guest instruction, and SysTick (clocked by the core clock) counts down
//! in virtual time, so a SysTick interval is a count of instructions, up to
//! a constant ratio that [`Counter::calibrate`] measures on a loop of known
//! length. QEMU has no DWT cycle counter to read instead: its Cortex-M
//! model does not implement the DWT.

use core::arch::asm;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// SysTick's counter is 24 bits wide.
const RELOAD: u32 = 0x00FF_FFFF;

/// Instructions in one pass of [`known_loop`]: ten `nop`, `subs`, `bne`.
const KNOWN_LOOP_INSTRUCTIONS: u64 = 12;

/// Passes of [`known_loop`] in a calibration run: long enough that the
/// counter's resolution (one count) is a small fraction of the run.
const CALIBRATION_PASSES: u32 = 200_000;

/// SysTick as a free-running down-counter, with the instructions-per-count
/// ratio once calibrated.
pub struct Counter {
    syst: SYST,
    /// Instructions of the calibration run, and the counts it took.
    ratio: (u64, u64),
}

impl Counter {
    /// Starts SysTick from the core clock, no interrupt, full 24-bit range,
    /// after raising the core clock as far as QEMU's model allows.
    pub fn new(mut syst: SYST) -> Self {
        fast_clock();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(RELOAD);
        syst.disable_interrupt();
        syst.clear_current();
        syst.enable_counter();
        Counter {
            syst,
            ratio: (1, 1),
        }
    }

    /// SysTick counts while `f` runs. Panics if the counter could have
    /// wrapped (2^24 counts, about 8.4e7 instructions at 5 per count): a
    /// run that long must be split.
    pub fn counts(&mut self, f: impl FnOnce()) -> u64 {
        // Restart the count so that the whole range is available, and wait
        // for the reload (writing CVR zeroes it; it reloads on the next
        // count) before clearing COUNTFLAG.
        self.syst.clear_current();
        while SYST::get_current() == 0 {}
        let _ = self.syst.has_wrapped();
        let start = SYST::get_current();
        f();
        let end = SYST::get_current();
        if self.syst.has_wrapped() {
            panic!("SysTick wrapped during a measurement: make the run shorter");
        }
        u64::from(start - end)
    }

    /// Measures instructions per SysTick count on [`known_loop`]: runs of
    /// `P`, `2 P` and `3 P` passes differ by `12 P` instructions each,
    /// whatever the fixed cost of a run. Panics unless both differences
    /// agree to a count: SysTick then runs on instruction time (QEMU with
    /// `-icount`), not on the host's clock. Returns `(instructions,
    /// counts)` of one difference.
    pub fn calibrate(&mut self) -> (u64, u64) {
        let one = self.counts(|| known_loop(CALIBRATION_PASSES));
        let two = self.counts(|| known_loop(2 * CALIBRATION_PASSES));
        let three = self.counts(|| known_loop(3 * CALIBRATION_PASSES));
        let (first, second) = (two - one, three - two);
        assert!(first > 0, "SysTick did not advance");
        assert!(
            first.abs_diff(second) <= 1,
            "SysTick is not counting instructions ({first} then {second} counts for the same \
             loop): run QEMU with -icount shift=0"
        );
        let instructions = KNOWN_LOOP_INSTRUCTIONS * u64::from(CALIBRATION_PASSES);
        self.ratio = (instructions, first);
        self.ratio
    }

    /// `counts` in tenths of an instruction, by the calibrated ratio,
    /// rounded to nearest.
    pub fn tenths(&self, counts: u64) -> u64 {
        let (instructions, per) = self.ratio;
        (counts * instructions * 10 + per / 2) / per
    }
}

/// The LM3S6965's run-mode clock configuration register.
const SYSCTL_RCC: usize = 0x400F_E060;

/// The system clock divisor field of RCC (bits 26:23).
const RCC_SYSDIV: u32 = 0xF << 23;

/// Sets the system clock divisor to one. QEMU's lm3s6965evb derives the
/// core clock from this field alone (a 5 ns period times the divisor; the
/// reset value 15 gives 12.5 MHz): at 200 MHz a SysTick count is 5
/// instructions under `-icount shift=0` instead of 80, so a single tick
/// is resolved to 5 instructions. A real chip would need its PLL set up
/// first (and allows no divisor below 3): this image is for QEMU only.
/// Calibration measures the ratio whatever the clock turns out to be.
fn fast_clock() {
    let rcc = SYSCTL_RCC as *mut u32;
    // SAFETY: RCC is an aligned, always-mapped system-control register of
    // this chip; nothing else in the image reads or writes it.
    #[allow(unsafe_code)]
    unsafe {
        let value = core::ptr::read_volatile(rcc);
        core::ptr::write_volatile(rcc, value & !RCC_SYSDIV);
    }
}

/// A loop of exactly [`KNOWN_LOOP_INSTRUCTIONS`] instructions per pass,
/// written in assembly so that the compiler cannot change its length.
#[inline(never)]
fn known_loop(passes: u32) {
    // SAFETY: only a register is changed (declared as clobbered); no memory
    // or stack is touched. `passes` is at least one, so `subs` reaches zero.
    #[allow(unsafe_code)]
    unsafe {
        asm!(
            "2:",
            "nop", "nop", "nop", "nop", "nop",
            "nop", "nop", "nop", "nop", "nop",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) passes.max(1) => _,
            options(nomem, nostack),
        );
    }
}
