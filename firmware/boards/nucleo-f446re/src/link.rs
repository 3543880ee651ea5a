//! The protocol's line: USART2 on PA2/PA3, wired on the Nucleo to the
//! ST-LINK's virtual COM port.
//!
//! Receiving is interrupt driven: the RXNE interrupt moves each byte into a
//! ring buffer at once, so no byte is lost (the USART holds one) while the
//! main loop runs a tick or decodes a long frame. Sending is polled from
//! the main loop, one byte whenever the data register is empty.

use core::cell::RefCell;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::interrupt::Mutex;
use heapless::Deque;
use helmsman_protocol::MAX_FRAME_LEN;
use stm32f4xx_hal::gpio::{PA2, PA3};
use stm32f4xx_hal::pac::{self, interrupt, USART2};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Rcc;
use stm32f4xx_hal::serial::{self, Rx, Serial, Tx};

/// Line rate. The ST-LINK/V2-1 bridge carries up to 2 Mbaud; at 115200
/// (11.5 KB/s) 100 Hz telemetry of ~40-byte frames uses a third of the
/// line. Faster subscriptions drop samples (the core keeps the newest).
pub const BAUD: u32 = 115_200;

/// Bytes the ring buffer holds: 90 ms of line at 115200 baud.
pub const RX_CAPACITY: usize = 1024;

static RX: Mutex<RefCell<Option<Rx<USART2>>>> = Mutex::new(RefCell::new(None));
static RING: Mutex<RefCell<Deque<u8, RX_CAPACITY>>> = Mutex::new(RefCell::new(Deque::new()));

/// Bytes dropped because the ring buffer was full.
pub static RX_OVERFLOWS: AtomicU32 = AtomicU32::new(0);
/// Bytes lost to a framing, noise or overrun error.
pub static RX_ERRORS: AtomicU32 = AtomicU32::new(0);

/// The sending half of the line and the frame being sent.
pub struct Link {
    tx: Tx<USART2>,
    frame: [u8; MAX_FRAME_LEN],
    len: usize,
    sent: usize,
}

impl Link {
    /// USART2 at [`BAUD`] 8N1 with its receive interrupt.
    pub fn new(usart: USART2, pins: (PA2, PA3), rcc: &mut Rcc) -> Self {
        let config = serial::Config::default().baudrate(BAUD.bps());
        let Ok(mut port): Result<Serial<USART2>, _> = usart.serial(pins, config, rcc) else {
            panic!("USART2 cannot run at {BAUD} baud");
        };
        port.listen(serial::Event::RxNotEmpty);
        let (tx, rx) = port.split();
        cortex_m::interrupt::free(|cs| RX.borrow(cs).replace(Some(rx)));
        // SAFETY: the handler shares only RX and RING, each behind a
        // critical section, and atomic counters.
        #[allow(unsafe_code)]
        unsafe {
            cortex_m::peripheral::NVIC::unmask(pac::Interrupt::USART2)
        };
        Link {
            tx,
            frame: [0; MAX_FRAME_LEN],
            len: 0,
            sent: 0,
        }
    }

    /// Moves received bytes into `out`; returns how many.
    pub fn take(&mut self, out: &mut [u8]) -> usize {
        cortex_m::interrupt::free(|cs| {
            let mut ring = RING.borrow(cs).borrow_mut();
            let mut n = 0;
            for slot in out.iter_mut() {
                match ring.pop_front() {
                    Some(byte) => *slot = byte,
                    None => break,
                }
                n += 1;
            }
            n
        })
    }

    /// Sends what the USART takes now, taking the next frame from `next`
    /// when the current one is out. Returns whether a byte moved.
    pub fn pump(
        &mut self,
        mut next: impl FnMut(&mut [u8; MAX_FRAME_LEN]) -> Option<usize>,
    ) -> bool {
        if self.sent == self.len {
            match next(&mut self.frame) {
                Some(len) => (self.len, self.sent) = (len, 0),
                None => return false,
            }
        }
        match self.tx.write(self.frame[self.sent]) {
            Ok(()) => {
                self.sent += 1;
                true
            }
            Err(_) => false,
        }
    }
}

/// Whether received bytes wait in the ring buffer. Takes the critical
/// section of the caller, which checks this and sleeps without letting an
/// interrupt in between.
pub fn has_input(cs: &cortex_m::interrupt::CriticalSection) -> bool {
    !RING.borrow(cs).borrow().is_empty()
}

#[interrupt]
fn USART2() {
    cortex_m::interrupt::free(|cs| {
        let mut rx = RX.borrow(cs).borrow_mut();
        let Some(rx) = rx.as_mut() else { return };
        let mut ring = RING.borrow(cs).borrow_mut();
        loop {
            match rx.read() {
                Ok(byte) => {
                    if ring.push_back(byte).is_err() {
                        RX_OVERFLOWS.fetch_add(1, Ordering::Relaxed);
                    }
                }
                Err(stm32f4xx_hal::nb::Error::WouldBlock) => break,
                // Reading the status then the data register cleared the
                // error; the byte is gone and the frame's CRC will say so.
                Err(stm32f4xx_hal::nb::Error::Other(_)) => {
                    RX_ERRORS.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    });
}
