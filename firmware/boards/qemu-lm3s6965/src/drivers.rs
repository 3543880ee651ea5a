//! The drivers' enable line: PB0, high = the bridges may conduct.
//!
//! The pin is written from the core's `Output::drivers_enabled` on every
//! tick and read back by the coil model, so the virtual bridges obey the
//! pin exactly as real ones obey their enable input, and a debugger (the
//! QEMU safety tests) can watch it in the GPIO data register.

use core::ptr::{read_volatile, write_volatile};

/// GPIO port B of the LM3S6965.
const GPIOB: usize = 0x4000_5000;
/// The pin's bit in port B.
const PIN: u32 = 1 << 0;
/// The data register masked to the pin: the address lines 9..2 select the
/// bits a read or write touches, so this one reaches PB0 only.
const DATA_PB0: usize = GPIOB + ((PIN as usize) << 2);
const DIR: usize = GPIOB + 0x400;
const DEN: usize = GPIOB + 0x51C;
/// Run-mode clock gating of the GPIO ports.
const SYSCTL_RCGC2: usize = 0x400F_E108;
const RCGC2_GPIOB: u32 = 1 << 1;

fn read(address: usize) -> u32 {
    // SAFETY: an aligned, always-mapped register of this chip.
    #[allow(unsafe_code)]
    unsafe {
        read_volatile(address as *const u32)
    }
}

fn write(address: usize, value: u32) {
    // SAFETY: an aligned, always-mapped register of this chip; PB0 is
    // used by nothing else, and the masked data address touches no other
    // pin.
    #[allow(unsafe_code)]
    unsafe {
        write_volatile(address as *mut u32, value)
    }
}

/// Makes PB0 an output, driven low: the drivers stay off until the first
/// tick says they may conduct.
pub fn init() {
    write(SYSCTL_RCGC2, read(SYSCTL_RCGC2) | RCGC2_GPIOB);
    write(DATA_PB0, 0);
    write(DEN, read(DEN) | PIN);
    write(DIR, read(DIR) | PIN);
}

/// Drives the enable line.
pub fn set_enabled(enabled: bool) {
    write(DATA_PB0, if enabled { PIN } else { 0 });
}

/// Whether the enable line is high, as the pin reads back.
pub fn enabled() -> bool {
    read(DATA_PB0) & PIN != 0
}
