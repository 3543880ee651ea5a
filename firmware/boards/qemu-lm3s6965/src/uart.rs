//! The PL011 UART0 of the LM3S6965 (0x4000_C000), the protocol's line.
//!
//! Receiving is interrupt driven: the ISR moves every byte out of the
//! hardware FIFO into a ring buffer at once, so bytes are not lost while the
//! main loop is busy with a tick or a long message. The main loop empties
//! the FIFO as well, so that a lost interrupt cannot leave the line deaf
//! (see [`take`]). Sending is polled from
//! the main loop into the 16-byte transmit FIFO, never blocking a tick.

use core::cell::RefCell;
use core::ptr::{read_volatile, write_volatile};
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::interrupt::Mutex;
use heapless::Deque;
use lm3s6965::interrupt;

const BASE: usize = 0x4000_C000;
const DR: usize = 0x000;
const FR: usize = 0x018;
const IBRD: usize = 0x024;
const FBRD: usize = 0x028;
const LCRH: usize = 0x02C;
const CTL: usize = 0x030;
const IM: usize = 0x038;
const ICR: usize = 0x044;

const FR_RXFE: u32 = 1 << 4;
const FR_TXFF: u32 = 1 << 5;
const LCRH_FEN: u32 = 1 << 4;
const LCRH_WLEN_8: u32 = 0b11 << 5;
const CTL_UARTEN: u32 = 1 << 0;
const CTL_TXE: u32 = 1 << 8;
const CTL_RXE: u32 = 1 << 9;
const IM_RX: u32 = 1 << 4;
const IM_RT: u32 = 1 << 6;
/// Framing, parity, break and overrun flags in the upper bits of DR.
const DR_ERRORS: u32 = 0xF00;

const SYSCTL_RCGC1: usize = 0x400F_E104;
const SYSCTL_RCGC2: usize = 0x400F_E108;
const GPIOA_AFSEL: usize = 0x4000_4420;
const GPIOA_DEN: usize = 0x4000_451C;

/// Bytes the ring buffer holds: 25 ms of line at QEMU's ~40 KB/s, more
/// than the longest the main loop spends away from it.
pub const RX_CAPACITY: usize = 1024;

static RX: Mutex<RefCell<Deque<u8, RX_CAPACITY>>> = Mutex::new(RefCell::new(Deque::new()));

/// Bytes dropped because the ring buffer was full.
pub static RX_OVERFLOWS: AtomicU32 = AtomicU32::new(0);
/// Bytes received with a framing, parity or overrun error (dropped).
pub static RX_ERRORS: AtomicU32 = AtomicU32::new(0);

/// Fault injection for the QEMU safety tests: while a debugger holds this
/// non-zero, the receive interrupt clears itself and takes nothing, as if
/// it had been lost (see [`take`]). Nothing in the image writes it; it is
/// zero from reset.
#[no_mangle]
#[allow(unsafe_code)] // `no_mangle`: the tests find it by name in the ELF.
pub static HELMSMAN_INJECT_RX_INTERRUPT_LOSS: AtomicU32 = AtomicU32::new(0);

fn read(offset: usize) -> u32 {
    read_at(BASE + offset)
}

fn read_at(address: usize) -> u32 {
    // SAFETY: an aligned, always-mapped peripheral register of this chip.
    #[allow(unsafe_code)]
    unsafe {
        read_volatile(address as *const u32)
    }
}

fn write_at(address: usize, value: u32) {
    // SAFETY: an aligned, always-mapped peripheral register of this chip;
    // only written during init (clock gates, pins) or owned by this module.
    #[allow(unsafe_code)]
    unsafe {
        write_volatile(address as *mut u32, value)
    }
}

fn write(offset: usize, value: u32) {
    write_at(BASE + offset, value);
}

/// Clocks, pins (PA0/PA1), 115200 8N1 at `core_hz`, FIFOs and the receive
/// interrupt.
pub fn init(core_hz: u32) {
    write_at(SYSCTL_RCGC1, read_at(SYSCTL_RCGC1) | 1); // UART0 clock
    write_at(SYSCTL_RCGC2, read_at(SYSCTL_RCGC2) | 1); // GPIO port A clock
    write_at(GPIOA_AFSEL, 0b11);
    write_at(GPIOA_DEN, 0b11);
    write(CTL, 0);
    // Divisor = core / (16 * baud), in 16.6 fixed point.
    let divisor_64 = (core_hz as u64 * 4) / 115_200;
    write(IBRD, (divisor_64 >> 6) as u32);
    write(FBRD, (divisor_64 & 0x3F) as u32);
    write(LCRH, LCRH_WLEN_8 | LCRH_FEN);
    write(ICR, 0x7FF);
    write(IM, IM_RX | IM_RT);
    write(CTL, CTL_UARTEN | CTL_TXE | CTL_RXE);
}

/// Moves received bytes into `out`; returns how many.
///
/// Empties the hardware FIFO into the ring first, as the interrupt does:
/// the main loop does not depend on the interrupt to see input. QEMU's
/// PL011 raises its receive interrupt only when a byte brings the FIFO to
/// its trigger level; bytes that arrive before [`init`] (after a reset,
/// while the host goes on sending) fill the FIFO, `init` clears the
/// interrupt, and no later byte can raise it again, since the full FIFO
/// takes none. Read only by the interrupt, the line would then stay deaf
/// for good while the ticks run on.
pub fn take(out: &mut [u8]) -> usize {
    cortex_m::interrupt::free(|cs| {
        let mut rx = RX.borrow(cs).borrow_mut();
        drain_fifo(&mut rx);
        let mut n = 0;
        for slot in out.iter_mut() {
            match rx.pop_front() {
                Some(byte) => *slot = byte,
                None => break,
            }
            n += 1;
        }
        n
    })
}

/// Whether received bytes wait, in the ring buffer or in the hardware
/// FIFO (see [`take`]). Takes the critical section of the caller, which
/// checks this and sleeps without letting an interrupt in between.
pub fn has_input(cs: &cortex_m::interrupt::CriticalSection) -> bool {
    !RX.borrow(cs).borrow().is_empty() || read(FR) & FR_RXFE == 0
}

/// Queues `byte` for sending if the transmit FIFO has room.
pub fn try_send(byte: u8) -> bool {
    if read(FR) & FR_TXFF != 0 {
        return false;
    }
    write(DR, byte as u32);
    true
}

#[interrupt]
fn UART0() {
    write(ICR, IM_RX | IM_RT);
    if HELMSMAN_INJECT_RX_INTERRUPT_LOSS.load(Ordering::Relaxed) != 0 {
        return;
    }
    cortex_m::interrupt::free(|cs| drain_fifo(&mut RX.borrow(cs).borrow_mut()));
}

/// Moves every byte of the hardware FIFO into the ring, counting the
/// damaged ones and those the full ring drops. Called with interrupts
/// masked.
fn drain_fifo(rx: &mut Deque<u8, RX_CAPACITY>) {
    while read(FR) & FR_RXFE == 0 {
        let word = read(DR);
        if word & DR_ERRORS != 0 {
            RX_ERRORS.fetch_add(1, Ordering::Relaxed);
        } else if rx.push_back(word as u8).is_err() {
            RX_OVERFLOWS.fetch_add(1, Ordering::Relaxed);
        }
    }
}
