//! The control tick: TIM2's update interrupt at [`TICK_HZ`].
//!
//! The interrupt only counts; the main loop runs the core once per counted
//! tick, one per pass, serving the line in between, so a long message
//! delays a tick by its decoding time and no tick is skipped.

use core::cell::RefCell;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::interrupt::Mutex;
use stm32f4xx_hal::pac::{self, interrupt, TIM2};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Rcc;
use stm32f4xx_hal::timer::{CounterHz, Event, Flag};

use helmsman_firmware::ticks::TickCounter;

/// Control ticks per second.
pub const TICK_HZ: u32 = 10_000;

static COUNT: AtomicU32 = AtomicU32::new(0);
static TIMER: Mutex<RefCell<Option<CounterHz<TIM2>>>> = Mutex::new(RefCell::new(None));

/// Starts TIM2 at [`TICK_HZ`] with its update interrupt.
pub fn start(tim2: TIM2, rcc: &mut Rcc) {
    let mut timer = tim2.counter_hz(rcc);
    // 10 kHz from the 90 MHz APB1 timer clock divides exactly.
    if timer.start(TICK_HZ.Hz()).is_err() {
        panic!("TIM2 cannot run at {TICK_HZ} Hz");
    }
    timer.listen(Event::Update);
    cortex_m::interrupt::free(|cs| TIMER.borrow(cs).replace(Some(timer)));
    // SAFETY: the handler shares only TIMER (behind a critical section)
    // and an atomic counter.
    #[allow(unsafe_code)]
    unsafe {
        cortex_m::peripheral::NVIC::unmask(pac::Interrupt::TIM2)
    };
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

#[interrupt]
fn TIM2() {
    cortex_m::interrupt::free(|cs| {
        if let Some(timer) = TIMER.borrow(cs).borrow_mut().as_mut() {
            timer.clear_flags(Flag::Update);
        }
    });
    COUNT.fetch_add(1, Ordering::Relaxed);
}
