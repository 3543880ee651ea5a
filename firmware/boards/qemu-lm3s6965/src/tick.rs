//! The control tick: SysTick at [`TICK_HZ`] from the core clock.
//!
//! The interrupt only counts; the main loop runs the core once per counted
//! tick, catching up if it fell behind, so the device tick stays in step
//! with the timer even when a long message delays one step.

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::exception;

use helmsman_firmware::ticks::TickCounter;

/// Core clock of QEMU's lm3s6965evb after reset.
pub const CORE_HZ: u32 = 12_500_000;

/// Control ticks per second.
pub const TICK_HZ: u32 = 10_000;

static COUNT: AtomicU32 = AtomicU32::new(0);

/// Fault injection for the QEMU safety tests: while a debugger holds this
/// non-zero, SysTick still interrupts but counts nothing, as if the tick
/// timer had stopped while the UART kept delivering frames. Nothing in
/// the image writes it; it is zero from reset.
#[no_mangle]
#[allow(unsafe_code)] // `no_mangle`: the tests find it by name in the ELF.
pub static HELMSMAN_INJECT_TICK_STALL: AtomicU32 = AtomicU32::new(0);

/// Starts SysTick.
pub fn start(mut syst: SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(CORE_HZ / TICK_HZ - 1);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
}

/// The device tick: the interrupt's count, widened to 64 bits.
pub struct Clock(TickCounter);

impl Clock {
    /// A clock at tick 0.
    pub const fn new() -> Self {
        Clock(TickCounter::new())
    }

    /// Ticks counted by the interrupt so far.
    pub fn now(&mut self) -> u64 {
        self.0.now(COUNT.load(Ordering::Relaxed))
    }
}

#[exception]
fn SysTick() {
    if HELMSMAN_INJECT_TICK_STALL.load(Ordering::Relaxed) == 0 {
        COUNT.fetch_add(1, Ordering::Relaxed);
    }
}
