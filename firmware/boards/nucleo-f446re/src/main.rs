//! helmsman firmware for the NUCLEO-F446RE.
//!
//! Thin binding of the device core to the board: 180 MHz from the
//! ST-LINK's 8 MHz clock, TIM2 as the 10 kHz control tick, the protocol on
//! USART2 (the ST-LINK virtual COM port), TIM1's three PWM channels with
//! three direction pins driving one H-bridge per coil pair, ADC1 sensing
//! the coil currents, and the independent watchdog armed. Pin map and
//! wiring: README.md beside this crate.
#![no_std]
#![no_main]

mod link;
mod sense;
mod tick;

use core::sync::atomic::Ordering;

use cortex_m_rt::entry;
use helmsman_firmware::{Config, CurrentSense, Device, HBridge, Identity, OutputStage};
use helmsman_protocol::Info;
use stm32f4xx_hal::gpio::{Output, PushPull, PC7};
use stm32f4xx_hal::pac;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config as RccConfig;
use stm32f4xx_hal::watchdog::IndependentWatchdog;

/// Segments in one program: two banks of 80-byte segments, 23 KiB at 128.
/// Building the device passes through about three copies on the stack, so
/// 128 leaves half of the 128 KiB of RAM free at the worst moment.
const PROGRAM_CAPACITY: usize = 128;

/// PWM frequency of the H-bridges: above hearing, and slow enough for the
/// bridges' switching losses. The coil's L/R of 14 ms smooths it to a
/// ripple of tens of mA.
const PWM_HZ: u32 = 20_000;

/// Bridge supply, V: the reference rig's 48 V (`CoilParams::v_max`).
const SUPPLY_V: f32 = 48.0;

/// Independent-watchdog timeout, ms. Only a completed tick that kept pace
/// feeds it (see the main loop): if the firmware hangs, or TIM2 stops
/// while the line keeps the loop busy, the chip resets, the PWM and enable
/// pins float, and the pull-downs on the drivers' inputs turn the bridges
/// off.
const IWDG_MS: u32 = 20;

/// Bytes handed to the core per call: small, so that no burst of input
/// delays a tick by much.
const RX_CHUNK: usize = 32;

#[entry]
fn main() -> ! {
    let Some(dp) = pac::Peripherals::take() else {
        panic!("peripherals taken twice");
    };
    // The ST-LINK feeds the F446 an 8 MHz clock (MCO, HSE bypass).
    let mut rcc = dp.RCC.freeze(
        RccConfig::hse(8.MHz())
            .bypass_hse_oscillator()
            .sysclk(180.MHz()),
    );
    // A debugger halting the core (a breakpoint, `probe-rs run` attaching)
    // must not let the watchdog reset the chip; in free run it counts.
    dp.DBGMCU
        .apb1_fz()
        .modify(|_, w| w.dbg_iwdg_stop().set_bit());
    let mut watchdog = IndependentWatchdog::new(dp.IWDG);
    watchdog.start(IWDG_MS.millis());

    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpiob = dp.GPIOB.split(&mut rcc);
    let gpioc = dp.GPIOC.split(&mut rcc);

    // Drivers off until everything is set up.
    let mut enable: PC7<Output<PushPull>> = gpioc.pc7.into_push_pull_output();
    enable.set_low();

    // TIM1 CH1..3 on PA8 (D7), PA9 (D8), PA10 (D2); directions on PB4 (D5),
    // PB5 (D4), PB10 (D6).
    let (_pwm, (ch1, ch2, ch3, ..)) = dp.TIM1.pwm_hz(PWM_HZ.Hz(), &mut rcc);
    let (mut ch1, mut ch2, mut ch3) = (
        ch1.with(gpioa.pa8),
        ch2.with(gpioa.pa9),
        ch3.with(gpioa.pa10),
    );
    ch1.enable();
    ch2.enable();
    ch3.enable();
    // The HAL sets the compare registers' preload, so a duty written
    // would take effect only at the next PWM period. An H-bridge zeroes
    // the duty before it moves the direction pin; buffered, the old duty
    // would drive the new direction for up to one period (50 µs). Without
    // the preload a duty takes effect at once, the zero before the pin.
    // SAFETY: TIM1 is set up above and not yet driven; only the three
    // channels' output-compare preload bits change, once.
    #[allow(unsafe_code)]
    unsafe {
        let tim1 = &*pac::TIM1::ptr();
        tim1.ccmr1_output()
            .modify(|_, w| w.ocpe(0).clear_bit().ocpe(1).clear_bit());
        tim1.ccmr2_output().modify(|_, w| w.ocpe(0).clear_bit());
    }
    let mut x = HBridge::new(ch1, gpiob.pb4.into_push_pull_output(), SUPPLY_V);
    let mut y = HBridge::new(ch2, gpiob.pb5.into_push_pull_output(), SUPPLY_V);
    let mut z = HBridge::new(ch3, gpiob.pb10.into_push_pull_output(), SUPPLY_V);

    let mut sense = sense::Sense::new(
        dp.ADC1,
        (
            gpioa.pa0.into_analog(),
            gpioa.pa1.into_analog(),
            gpioa.pa4.into_analog(),
        ),
        &mut rcc,
    );

    let device = make_device();
    let mut link = link::Link::new(dp.USART2, (gpioa.pa2, gpioa.pa3), &mut rcc);
    let mut status_led = gpioa.pa5.into_push_pull_output();

    // The drivers stay disabled until the first tick says they may
    // conduct.
    apply(&mut x, &mut y, &mut z, [0.0; 3]);
    tick::start(dp.TIM2, &mut rcc);

    // The watchdog is fed after a tick only if no more than this many
    // were pending behind it: the backlog past which the core latches
    // `TickOverrun`. A loop that stays further behind its timer no longer
    // proves that it keeps pace, and the watchdog runs out unless it
    // catches up.
    let max_backlog = device.config().max_tick_backlog;
    let mut clock = tick::Clock::new();
    let mut done: u64 = 0;
    let mut rx = [0u8; RX_CHUNK];
    loop {
        // At most one tick per pass, the line served after each.
        let now = clock.now();
        if done < now {
            // Timer ticks pending beyond the one run now: zero while the
            // loop keeps pace.
            let backlog = u32::try_from(now - done - 1).unwrap_or(u32::MAX);
            done += 1;
            device.note_link_errors(
                link::RX_OVERFLOWS.load(Ordering::Relaxed),
                link::RX_ERRORS.load(Ordering::Relaxed),
            );
            device.note_timing(backlog);
            let Ok(measured) = sense.read();
            let out = device.tick(done, measured);
            // Disabled before the voltages change, enabled only after:
            // a fault or an emergency stop takes the bridges off on the
            // tick it arrives, whatever their PWM inputs do (a shorted
            // bridge conducts at duty 0).
            if !out.drivers_enabled {
                enable.set_low();
            }
            apply(&mut x, &mut y, &mut z, out.voltage_v);
            if out.drivers_enabled {
                enable.set_high();
            }
            // LD2 lit while any field is commanded.
            if out.setpoint_mt == [0.0; 3] {
                status_led.set_low();
            } else {
                status_led.set_high();
            }
            // Fed only by ticks that complete and keep pace: a stopped
            // TIM2 or a loop that cannot keep up ends in a reset, however
            // busy the line keeps the loop.
            if backlog <= max_backlog {
                watchdog.feed();
            }
        }

        let n = link.take(&mut rx);
        if n > 0 {
            device.receive(done, &rx[..n]);
        }
        while link.pump(|frame| device.pop_tx(frame)) {}

        idle(&mut clock, done);
    }
}

/// Sleeps until TIM2 or USART2 interrupts, unless one already has work
/// waiting. The check runs with interrupts masked: an interrupt that comes
/// after it stays pending, and a pending interrupt makes `wfi` return even
/// while masked, so it is taken once they are unmasked. Checked unmasked,
/// a tick that came between the check and `wfi` would sleep until the
/// next interrupt, up to a tick late, and then two would run back to back.
fn idle(clock: &mut tick::Clock, done: u64) {
    cortex_m::interrupt::free(|cs| {
        if done == clock.now() && !link::has_input(cs) {
            cortex_m::asm::wfi();
        }
    });
}

/// Applies the three voltages. GPIO and PWM writes on this chip cannot
/// fail (their error type is `Infallible`), so nothing is lost here.
fn apply(
    x: &mut impl OutputStage,
    y: &mut impl OutputStage,
    z: &mut impl OutputStage,
    v: [f32; 3],
) {
    let _ = x.apply(v[0]);
    let _ = y.apply(v[1]);
    let _ = z.apply(v[2]);
}

/// The device core, in a static (`.bss`) so that the size report shows it.
/// Not inlined, so that the copies made while building it live in this
/// function's stack frame, which is gone once it returns.
#[inline(never)]
fn make_device() -> &'static mut Device<PROGRAM_CAPACITY> {
    let config = Config {
        tick_hz: tick::TICK_HZ,
        current_sense: true,
        // Past it a reading saturates and could not show an overcurrent:
        // the core keeps each trip below 0.9 of it (14.85 A).
        sense_range_a: [sense::RANGE_A; 3],
        // The longest legitimate pause of the ticks is a 128-segment
        // `ProgramCommit`, estimated at 0.6 ms (6 ticks) on this chip; the
        // core's default of 2 would latch `TickOverrun` on it. 10 ticks
        // (1 ms late) are harmless to coils whose time constants are tens
        // of ms, and a stalled timer still ends in the 20 ms watchdog.
        max_tick_backlog: 10,
        // The coils are the reference pair (2 mT/A on each axis); `Info`
        // reports these constants, so a host's `I × k` uses the same ones
        // the current loop does. A rig with other coils sets `coils` here.
        ..Config::default()
    };
    let identity = Identity {
        firmware: "helmsman-nucleo-f446re",
        version: env!("CARGO_PKG_VERSION"),
        capabilities: Info::CAP_CURRENT_SENSE | Info::CAP_TELEMETRY | Info::CAP_START_AT_TICK,
    };
    match cortex_m::singleton!(: Device<PROGRAM_CAPACITY> = Device::new(config, identity)) {
        Some(device) => device,
        None => panic!("device created twice"),
    }
}

/// What every fatal path leaves behind: interrupts off, the PWM compare
/// registers zeroed and the drivers' enable line low, so the bridges stop
/// at once; nothing feeds the watchdog any more, so the chip resets within
/// [`IWDG_MS`] and the pull-downs hold the drivers off. Uses no state of
/// the code that failed, and little stack.
fn safe_state() {
    cortex_m::interrupt::disable();
    // SAFETY: nothing else runs any more; writing the compare registers
    // and the enable pin's reset bit cannot break an invariant of code
    // that will never run again.
    #[allow(unsafe_code)]
    unsafe {
        (*pac::GPIOC::ptr()).bsrr().write(|w| w.br7().set_bit());
        let tim1 = &*pac::TIM1::ptr();
        tim1.ccr(0).write(|w| w.bits(0));
        tim1.ccr(1).write(|w| w.bits(0));
        tim1.ccr(2).write(|w| w.bits(0));
    }
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    safe_state();
    wait_for_reset()
}

// The HardFault vector. A HardFault may be a stack overflow (the stack
// sits at the bottom of RAM, below `.data` and `.bss`, so running off its
// end faults on the RAM boundary instead of overwriting the device); then
// the stack pointer is below RAM and the first push would fault again and
// lock the core up with the PWM running. So before anything else the
// stack pointer goes back to the top of the stack: nothing returns from a
// HardFault here, and what the stack held is not needed any more.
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
/// state as a panic.
extern "C" fn hard_fault() -> ! {
    safe_state();
    wait_for_reset()
}

/// Spins until the unfed watchdog resets the chip.
fn wait_for_reset() -> ! {
    loop {
        cortex_m::asm::nop();
    }
}
