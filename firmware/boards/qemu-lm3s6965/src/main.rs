//! helmsman firmware for the LM3S6965 as QEMU emulates it
//! (`qemu-system-arm -machine lm3s6965evb`).
//!
//! Thin binding of the device core to this chip: SysTick is the control
//! tick, UART0 carries the protocol, and a first-order R-L model per axis
//! plays the coils, so the core's current loop and safety checks run as on
//! a board and telemetry shows coil currents. PB0 is the drivers' enable
//! line, which the coil model obeys; the chip's watchdog is fed by
//! completed ticks only. A panic or a HardFault ends QEMU with a failure
//! status (semihosting), so a test sees it.
#![no_std]
#![no_main]

mod coil;
mod drivers;
mod tick;
mod uart;
mod watchdog;

use core::sync::atomic::Ordering;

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

/// Watchdog timeout, ms: how long after the last completed tick the chip
/// resets. Longer than a board's (the Nucleo's is 20 ms) because QEMU's
/// guest clock can leap: with `-icount shift=2` a sleeping guest's clock
/// follows the host's, and on a loaded host QEMU may run late and then
/// make up the whole delay at once, expiring the watchdog twice (a reset)
/// before the guest runs again. 500 ms is the leap the link watchdog
/// (500 ms) already has to survive.
const WATCHDOG_MS: u32 = 500;

/// The tick backlog past which the core latches `TickOverrun` here (a
/// board uses the core's default of 2): a leap of the guest clock (see
/// [`WATCHDOG_MS`]) makes SysTick catch up with back-to-back interrupts,
/// so this image tolerates a backlog of the same 500 ms.
const MAX_TICK_BACKLOG: u32 = 5000;

#[entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        panic!("core peripherals taken twice");
    };
    drivers::init();
    let device = make_device();
    let mut coils = coil::Coils::new(&device.config().coils, device.config().dt());

    uart::init(tick::CORE_HZ);
    // SAFETY: the UART0 handler shares only the receive ring, which it
    // reaches through a critical section.
    #[allow(unsafe_code)]
    unsafe {
        NVIC::unmask(lm3s6965::Interrupt::UART0)
    };
    watchdog::start(tick::CORE_HZ, WATCHDOG_MS);
    tick::start(cp.SYST);

    // The watchdog is fed after a tick only if no more than this many
    // were pending behind it: the backlog past which the core latches
    // `TickOverrun`. A loop that stays further behind its timer no longer
    // proves that it keeps pace, and the watchdog runs out unless it
    // catches up.
    let max_backlog = device.config().max_tick_backlog;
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
        let now = clock.now();
        if done < now {
            // Timer ticks pending beyond the one run now: zero while the
            // loop keeps pace.
            let backlog = u32::try_from(now - done - 1).unwrap_or(u32::MAX);
            done += 1;
            device.note_link_errors(
                uart::RX_OVERFLOWS.load(Ordering::Relaxed),
                uart::RX_ERRORS.load(Ordering::Relaxed),
            );
            device.note_timing(backlog);
            // The coil currents that the previous tick's voltage produced.
            let out = device.tick(done, coils.current_a());
            drivers::set_enabled(out.drivers_enabled);
            // The model obeys the pin, not the core's wish.
            coils.step(out.voltage_v, drivers::enabled());
            // Fed only by ticks that complete and keep pace: a stopped
            // timer or a loop that cannot keep up ends in a reset, however
            // busy the line keeps the loop.
            if backlog <= max_backlog {
                watchdog::feed();
            }
            busy = true;
        }

        let n = uart::take(&mut rx);
        if n > 0 {
            device.receive(done, &rx[..n]);
            busy = true;
        }
        busy |= tx.pump(device);

        if !busy {
            idle(&mut clock, done);
        }
    }
}

/// Sleeps until SysTick or UART0 interrupts, unless one already has work
/// waiting. The check runs with interrupts masked: an interrupt that comes
/// after it stays pending, and a pending interrupt makes `wfi` return even
/// while masked, so it is taken once they are unmasked. Checked unmasked,
/// a tick that came between the check and `wfi` would sleep until the
/// next interrupt, up to a tick late, and then two would run back to back.
fn idle(clock: &mut tick::Clock, done: u64) {
    cortex_m::interrupt::free(|cs| {
        if done == clock.now() && !uart::has_input(cs) {
            cortex_m::asm::wfi();
        }
    });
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
        max_tick_backlog: MAX_TICK_BACKLOG,
        // The coils are the reference pair (2 mT/A on each axis); `Info`
        // reports these constants, so a host's `I × k` uses the same ones
        // the current loop does. A rig with other coils sets `coils` here.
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

/// What every fatal path leaves behind: interrupts off and the drivers'
/// enable line low, so the virtual bridges conduct nothing (the coil model
/// is no longer stepped either). Touches no stack beyond its own frame
/// and no state but the pin.
fn safe_state() {
    cortex_m::interrupt::disable();
    drivers::set_enabled(false);
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    safe_state();
    cortex_m_semihosting::hprintln!("helmsman-qemu: {}", info);
    exit_failure()
}

// The HardFault vector. A HardFault may be a stack overflow (the stack
// sits at the bottom of RAM, below `.data` and `.bss`, so running off its
// end faults on the RAM boundary instead of overwriting the device); then
// the stack pointer is below RAM and the first push would fault again and
// lock the core up. So before anything else the stack pointer goes back
// to the top of the stack: nothing returns from a HardFault here, and
// what the stack held is not needed any more.
core::arch::global_asm!(
    ".section .text.HardFault, \"ax\", %progbits",
    ".global HardFault",
    ".type HardFault, %function",
    ".thumb_func",
    "HardFault:",
    "movw r0, :lower16:_stack_start",
    "movt r0, :upper16:_stack_start",
    "msr msp, r0",
    "b {handler}",
    handler = sym hard_fault,
);

/// The HardFault handler proper, entered with a fresh stack: the same safe
/// state as a panic, then QEMU ends with a failure status so that a test
/// sees the fault.
extern "C" fn hard_fault() -> ! {
    safe_state();
    cortex_m_semihosting::hprintln!("helmsman-qemu: HardFault");
    exit_failure()
}

/// Ends QEMU with a failure status (semihosting); stops here if the
/// debugger does not take the request.
fn exit_failure() -> ! {
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
