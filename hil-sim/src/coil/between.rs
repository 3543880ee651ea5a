//! The coil currents between control ticks.
//!
//! The driver holds its voltage over a tick, but the current of an R-L coil
//! is continuous: over a tick it moves along an exponential from its value
//! at the tick's start to its value at the tick's end. The world sees it as
//! the straight line between the two (within `ΔI dt / 8τ` of the
//! exponential: 1 % of the tick's change at a 1 ms tick on the reference
//! coil's 14 ms time constant), not as a staircase held over each tick,
//! whose half-tick lead and jumps would grow with the tick.

/// Currents (A per axis) at the ends of a run of consecutive ticks.
#[derive(Debug, Clone, Copy)]
pub struct TickCurrents<'a> {
    /// Seconds per tick.
    pub tick_s: f64,
    /// Index of the first tick of the run (tick `k` spans
    /// `[k tick_s, (k + 1) tick_s)`).
    pub first: u64,
    /// The currents at the start of tick `first`.
    pub before: [f64; 3],
    /// The currents at the end of each tick from `first` on.
    pub after: &'a [[f64; 3]],
}

impl TickCurrents<'_> {
    /// The currents at time `t` (s from tick 0): linear within a tick,
    /// held at the run's ends outside it. An empty run gives `before`.
    pub fn at(&self, t: f64) -> [f64; 3] {
        let Some(last) = self.after.len().checked_sub(1) else {
            return self.before;
        };
        // Time in ticks from the run's start, then the tick and how far
        // into it (taken from the absolute time, so that two callers with
        // runs starting at different ticks agree to the last bit).
        let x = t / self.tick_s;
        let k = ((x.floor() - self.first as f64).max(0.0) as usize).min(last);
        let f = (x - (self.first + k as u64) as f64).clamp(0.0, 1.0);
        let a = if k == 0 {
            self.before
        } else {
            self.after[k - 1]
        };
        let b = self.after[k];
        [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RUN: [[f64; 3]; 3] = [[1.0, 0.0, -1.0], [3.0, 0.0, -1.0], [3.0, 2.0, 0.0]];

    fn run(first: u64) -> TickCurrents<'static> {
        TickCurrents {
            tick_s: 1e-3,
            first,
            before: [0.0; 3],
            after: &RUN,
        }
    }

    #[test]
    fn tick_boundaries_take_the_values_at_the_ends_of_ticks() {
        let c = run(0);
        assert_eq!(c.at(0.0), [0.0; 3]);
        assert_eq!(c.at(1e-3), RUN[0]);
        assert_eq!(c.at(2e-3), RUN[1]);
        assert_eq!(c.at(3e-3), RUN[2]);
    }

    #[test]
    fn within_a_tick_the_current_is_the_straight_line() {
        let c = run(0);
        assert_eq!(c.at(0.5e-3), [0.5, 0.0, -0.5]);
        let q = c.at(2.25e-3);
        for (got, want) in q.iter().zip([3.0, 0.5, -0.75]) {
            assert!((got - want).abs() < 1e-12, "{q:?}");
        }
    }

    #[test]
    fn outside_the_run_the_ends_are_held() {
        let c = run(10);
        assert_eq!(c.at(0.0), [0.0; 3]);
        assert_eq!(c.at(10e-3), [0.0; 3]);
        assert_eq!(c.at(1.0), RUN[2]);
        let empty = TickCurrents {
            after: &[],
            ..run(0)
        };
        assert_eq!(empty.at(5e-3), [0.0; 3]);
    }

    #[test]
    fn a_run_split_in_two_gives_the_same_currents_to_the_bit() {
        // What the simulator does with its batches, against one run over
        // the whole recording.
        let whole = run(0);
        let second = TickCurrents {
            tick_s: 1e-3,
            first: 1,
            before: RUN[0],
            after: &RUN[1..],
        };
        for i in 0..=200 {
            let t = 1e-3 + i as f64 * 1e-5;
            assert_eq!(whole.at(t), second.at(t), "t {t}");
        }
    }
}
