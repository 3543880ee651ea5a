//! Instruction counts of the firmware's sine methods per 3-axis sample and
//! of a whole `Device::tick`, on a Cortex-M as QEMU emulates it.
//!
//! Run under `qemu-system-arm -icount shift=0` (see `run` and the README):
//! SysTick then counts guest instructions, calibrated against a loop of
//! known length. The report goes out through semihosting, and QEMU exits
//! with success when it is complete. These are instruction counts of an
//! emulator, not cycle counts of a chip.
#![no_std]
#![no_main]

mod counter;
mod sines;
mod ticks;
mod whatif;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use helmsman_firmware::sine::{Method, DEFAULT};

use counter::Counter;

/// The target this image was built for, for the report's heading.
const TARGET: &str = if cfg!(target_abi = "eabihf") {
    "thumbv7em-none-eabihf (Cortex-M4F, FPU)"
} else {
    "thumbv7m-none-eabi (Cortex-M3, soft float)"
};

/// Tenths as a decimal, e.g. `123` as `12.3`.
struct Tenths(u64);

impl core::fmt::Display for Tenths {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}.{}", self.0 / 10, self.0 % 10)
    }
}

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        panic!("core peripherals taken twice");
    };
    let mut counter = Counter::new(cp.SYST);
    let (instructions, counts) = counter.calibrate();
    hprintln!("target: {}", TARGET);
    hprintln!(
        "calibration: {} instructions in {} SysTick counts",
        instructions,
        counts
    );

    let empty = sines::empty(&mut counter);
    hprintln!(
        "sine methods, instructions per 3-axis sample (mean of {} samples over a turn; empty loop {} subtracted):",
        sines::SAMPLES,
        Tenths(empty)
    );
    hprintln!("| method | instructions | with loop |");
    hprintln!("|---|---:|---:|");
    for method in Method::ALL {
        let cost = sines::cost(&mut counter, method, empty);
        let mark = if method == DEFAULT { " (default)" } else { "" };
        hprintln!(
            "| {}{} | {} | {} |",
            method.name(),
            mark,
            Tenths(cost.sines),
            Tenths(cost.with_loop)
        );
    }

    // The variant's cost means something only if it computes the same.
    assert!(
        whatif::matches_poly7(),
        "the i64 fold differs from poly7-minimax"
    );
    let variant = sines::cost_of(&mut counter, whatif::poly7_i64_fold, empty);
    hprintln!(
        "| poly7-minimax, former fold in i64 (not in the firmware; same bits) | {} | {} |",
        Tenths(variant.sines),
        Tenths(variant.with_loop)
    );

    hprintln!(
        "Device::tick, instructions per tick (mean of {} ticks; cheapest and dearest single tick, +-1 SysTick count):",
        ticks::TICKS
    );
    hprintln!("| scene | instructions | cheapest | dearest | state after |");
    hprintln!("|---|---:|---:|---:|---|");
    for scene in ticks::Scene::ALL {
        let t = ticks::cost(&mut counter, scene);
        // A device that faulted or stopped would tick cheaper: its count
        // would not be the scene's.
        assert_eq!(t.state, scene.expected_state(), "{}", scene.name());
        hprintln!(
            "| {} | {} | {} | {} | {:?} |",
            scene.name(),
            Tenths(t.per_tick),
            Tenths(t.range.0),
            Tenths(t.range.1),
            t.state
        );
    }

    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    hprintln!("helmsman-cycles: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
