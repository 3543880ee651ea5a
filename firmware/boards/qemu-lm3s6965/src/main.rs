//! helmsman firmware for the LM3S6965 as QEMU emulates it
//! (`qemu-system-arm -machine lm3s6965evb`).
//!
//! Thin binding of the device core to this chip: SysTick is the control
//! tick, UART0 carries the protocol, and a first-order R-L model per axis
//! plays the coils, so the core's current loop and safety checks run as on
//! a board and telemetry shows coil currents. A panic ends QEMU with a
//! failure status (semihosting), so a test sees it.
#![no_std]
#![no_main]

mod coil;
mod tick;
mod uart;

use cortex_m::peripheral::NVIC;
use cortex_m_rt::entry;
use helmsman_firmware::{Config, Device, Identity};
use helmsman_protocol::{Info, MAX_FRAME_LEN};

/// Segments in one program. The device (two banks of 80-byte segments)
/// is 12.4 KiB at 64, but building it passes through about three copies on
/// the stack (no placement construction in Rust), so 64 is the most whose
/// construction fits beside the static copy in 64 KiB of RAM with room
/// to spare; 96 already overflows the stack into `.bss`.
const PROGRAM_CAPACITY: usize = 64;

/// Bytes handed to the core per call: small, so that no burst of input
/// delays a tick by much.
const RX_CHUNK: usize = 32;

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        panic!("core peripherals taken twice");
    };
    let device = make_device();
    let mut coils = coil::Coils::new(&device.config().coils, device.config().dt());

    uart::init(tick::CORE_HZ);
    // SAFETY: the UART0 handler shares only the receive ring, which it
    // reaches through a critical section.
    #[allow(unsafe_code)]
    unsafe {
        NVIC::unmask(lm3s6965::Interrupt::UART0)
    };
    tick::start(cp.SYST);

    let mut clock = tick::Clock::new();
    let mut done: u64 = 0;
    let mut rx = [0u8; RX_CHUNK];
    let mut tx = Transmitter::new();
    loop {
        let mut busy = false;

        // At most one tick per pass, and the line served after each: when
        // the core falls behind the timer (QEMU on a loaded host gives the
        // guest fewer instructions per tick), device time lags but requests
        // are still answered and no telemetry sample overwrites the last.
        if done < clock.now() {
            done += 1;
            // The coil currents that the previous tick's voltage produced.
            let out = device.tick(done, coils.current_a());
            coils.step(out.voltage_v);
            busy = true;
        }

        let n = uart::take(&mut rx);
        if n > 0 {
            device.receive(done, &rx[..n]);
            busy = true;
        }
        busy |= tx.pump(device);

        if !busy {
            // SysTick or UART0 wakes the core; at worst one tick later.
            cortex_m::asm::wfi();
        }
    }
}

/// The frame being sent, fed byte by byte into the UART's FIFO.
struct Transmitter {
    frame: [u8; MAX_FRAME_LEN],
    len: usize,
    sent: usize,
}

impl Transmitter {
    const fn new() -> Self {
        Transmitter {
            frame: [0; MAX_FRAME_LEN],
            len: 0,
            sent: 0,
        }
    }

    /// Sends what the FIFO takes, taking the core's next frame when the
    /// current one is out. Returns whether any byte moved.
    fn pump(&mut self, device: &mut Device<PROGRAM_CAPACITY>) -> bool {
        let mut moved = false;
        loop {
            if self.sent == self.len {
                match device.pop_tx(&mut self.frame) {
                    Some(len) => (self.len, self.sent) = (len, 0),
                    None => return moved,
                }
            }
            while self.sent < self.len {
                if !uart::try_send(self.frame[self.sent]) {
                    return moved;
                }
                self.sent += 1;
                moved = true;
            }
        }
    }
}

/// The device core, in a static (`.bss`): the program store is most of
/// the RAM this image uses, and the size report should show it. Not
/// inlined, so that the copies made while building it live in this
/// function's stack frame, which is gone once it returns.
#[inline(never)]
fn make_device() -> &'static mut Device<PROGRAM_CAPACITY> {
    let config = Config {
        tick_hz: tick::TICK_HZ,
        ..Config::default()
    };
    let identity = Identity {
        firmware: "helmsman-qemu",
        version: env!("CARGO_PKG_VERSION"),
        // The coils are a model, but their currents are fed back as a
        // sensor's would be.
        capabilities: Info::CAP_SIMULATED
            | Info::CAP_CURRENT_SENSE
            | Info::CAP_TELEMETRY
            | Info::CAP_START_AT_TICK,
    };
    match cortex_m::singleton!(: Device<PROGRAM_CAPACITY> = Device::new(config, identity)) {
        Some(device) => device,
        None => panic!("device created twice"),
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    cortex_m_semihosting::hprintln!("helmsman-qemu: {}", info);
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
