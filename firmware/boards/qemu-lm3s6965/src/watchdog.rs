//! The LM3S6965's watchdog timer (WDT0, 0x4000_0000), which QEMU models:
//! its counter runs down from the load value; the first time it reaches
//! zero it raises its interrupt (left masked in the NVIC here), the second
//! time, without a feed in between, it resets the chip.

use core::ptr::{read_volatile, write_volatile};

const BASE: usize = 0x4000_0000;
const LOAD: usize = BASE;
const CTL: usize = BASE + 0x008;
const ICR: usize = BASE + 0x00C;
const CTL_INTEN: u32 = 1 << 0;
const CTL_RESEN: u32 = 1 << 1;
/// Run-mode clock gating of the watchdog and other peripherals.
const SYSCTL_RCGC0: usize = 0x400F_E100;
const RCGC0_WDT: u32 = 1 << 3;

fn read(address: usize) -> u32 {
    // SAFETY: an aligned, always-mapped register of this chip.
    #[allow(unsafe_code)]
    unsafe {
        read_volatile(address as *const u32)
    }
}

fn write(address: usize, value: u32) {
    // SAFETY: an aligned, always-mapped register of this chip, owned by
    // this module.
    #[allow(unsafe_code)]
    unsafe {
        write_volatile(address as *mut u32, value)
    }
}

/// Starts the watchdog so that it resets the chip `timeout_ms` after the
/// last [`feed`], counting at `clock_hz`. Once started it cannot be
/// stopped short of a reset.
pub fn start(clock_hz: u32, timeout_ms: u32) {
    write(SYSCTL_RCGC0, read(SYSCTL_RCGC0) | RCGC0_WDT);
    // The reset comes on the second expiry: half the timeout each.
    let load = u64::from(clock_hz) * u64::from(timeout_ms) / 2000;
    write(LOAD, u32::try_from(load).unwrap_or(u32::MAX));
    write(CTL, CTL_INTEN | CTL_RESEN);
}

/// Restarts the count from the load value and clears a first expiry.
pub fn feed() {
    write(ICR, 1);
}
