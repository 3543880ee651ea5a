//! The device tick from a board's 32-bit interrupt counter.
//!
//! A board's timer interrupt only counts, in a `u32` (the widest atomic a
//! Cortex-M3 has); the main loop reads the count and runs the core once per
//! counted tick. At 10 kHz a `u32` wraps after five days, so the loop widens
//! the count into the core's `u64` tick.

/// Widens a wrapping `u32` count into a `u64` tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TickCounter {
    seen: u32,
    now: u64,
}

impl TickCounter {
    /// A counter at tick 0, for a count that starts at 0.
    pub const fn new() -> Self {
        TickCounter { seen: 0, now: 0 }
    }

    /// The tick for the interrupt's `count` now. It must be read at least
    /// once per 2^32 counts: a wrap in between would be lost.
    pub fn now(&mut self, count: u32) -> u64 {
        self.now += u64::from(count.wrapping_sub(self.seen));
        self.seen = count;
        self.now
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_on_through_the_wrap_of_the_interrupt_counter() {
        let mut c = TickCounter::new();
        assert_eq!(c.now(0), 0);
        assert_eq!(c.now(10), 10);
        assert_eq!(c.now(u32::MAX), u64::from(u32::MAX));
        // The counter wraps to 5: six more ticks.
        assert_eq!(c.now(5), u64::from(u32::MAX) + 6);
        assert_eq!(c.now(5), u64::from(u32::MAX) + 6);
    }
}
