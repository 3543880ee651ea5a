//! The coil currents between control ticks.
//!
//! The driver holds its voltage over a tick, but the current of an R-L coil
//! is continuous: over a tick it moves along an exponential from its value
//! at the tick's start to its value at the tick's end. The world sees it as
//! the straight line between the two (within `ΔI dt / 8τ` of the
//! exponential: 1 % of the tick's change at a 1 ms tick on the reference
//! coil's 14 ms time constant), not as a staircase held over each tick,
//! whose half-tick lead and jumps would grow with the tick.

use std::cell::Cell;

use super::{FieldModel, Rig};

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
        // The tick and how far into it, from the absolute time, so that two
        // callers with runs starting at different ticks agree to the last
        // bit inside a tick they share.
        let x = t / self.tick_s;
        let k = ((x.floor() - self.first as f64).max(0.0) as usize).min(last);
        let f = (x - (self.first + k as u64) as f64).clamp(0.0, 1.0);
        let a = if k == 0 {
            self.before
        } else {
            self.after[k - 1]
        };
        let b = self.after[k];
        // Weighted, not `a + (b - a) f`: exact at both ends of the tick,
        // so that a run's last value is its last current to the bit, as the
        // next run's `before` is.
        [0, 1, 2].map(|i| a[i] * (1.0 - f) + b[i] * f)
    }
}

/// The field of a run's currents at a point and a time, as the world asks
/// for it: once per module and sub-step, every module at the same time. The
/// currents at a time are interpolated once for all the modules that ask at
/// it, and the uniform field, the same at every point, is taken once too.
#[derive(Debug)]
pub struct FieldOfCurrents<'a> {
    rig: &'a Rig,
    model: FieldModel,
    currents: TickCurrents<'a>,
    /// The last time asked (NaN before the first), its currents (A) and,
    /// for the uniform model, its field (T).
    last: Cell<(f64, [f64; 3], [f64; 3])>,
}

impl<'a> FieldOfCurrents<'a> {
    /// The field of `rig` under `currents` by `model`.
    pub fn new(rig: &'a Rig, model: FieldModel, currents: TickCurrents<'a>) -> Self {
        FieldOfCurrents {
            rig,
            model,
            currents,
            last: Cell::new((f64::NAN, [0.0; 3], [0.0; 3])),
        }
    }

    /// The field (T) at `point_m` at time `t` (s): `rig.field_t` of the
    /// currents at `t`, to the bit.
    pub fn at(&self, point_m: [f64; 3], t: f64) -> [f64; 3] {
        let (t0, i0, b0) = self.last.get();
        if t0 == t {
            return match self.model {
                FieldModel::Uniform => b0,
                FieldModel::Exact => self.rig.field_t(i0, point_m, self.model),
            };
        }
        let i = self.currents.at(t);
        let b = self.rig.field_t(i, point_m, self.model);
        self.last.set((t, i, b));
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Currents that are not small integers, so that rounding shows.
    const RUN: [[f64; 3]; 3] = [[0.29, 0.0, -1.1], [3.3, 0.7, -1.1], [3.3, 2.9, 0.1]];
    const BEFORE: [f64; 3] = [0.1, -0.3, 0.7];

    fn run(first: u64) -> TickCurrents<'static> {
        TickCurrents {
            tick_s: 1e-4,
            first,
            before: BEFORE,
            after: &RUN,
        }
    }

    #[test]
    fn the_field_of_the_currents_is_the_rigs_to_the_bit_at_every_point_and_time() {
        let rig = Rig::default();
        let currents = run(0);
        let points = [[0.0; 3], [0.015, -0.02, 0.003], [-0.04, 0.01, 0.0]];
        for model in [FieldModel::Uniform, FieldModel::Exact] {
            let field = FieldOfCurrents::new(&rig, model, currents);
            // Several points at one time (the modules of a sub-step), then
            // the next time, and back to an earlier one.
            for t in [0.3e-4, 0.3e-4, 1.7e-4, 2.9e-4, 0.3e-4, 5e-4] {
                for p in points {
                    let want = rig.field_t(currents.at(t), p, model);
                    assert_eq!(field.at(p, t), want, "{model:?} t {t} at {p:?}");
                }
            }
        }
        // The exact field differs between the points: the second point at a
        // time is not given the first one's field.
        let exact = FieldOfCurrents::new(&rig, FieldModel::Exact, currents);
        assert_ne!(exact.at(points[0], 1e-4), exact.at(points[2], 1e-4));
    }

    #[test]
    fn tick_boundaries_take_the_values_at_the_ends_of_ticks() {
        let c = run(0);
        assert_eq!(c.at(0.0), BEFORE);
        for (k, want) in RUN.iter().enumerate() {
            let got = c.at((k + 1) as f64 * 1e-4);
            for (g, w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-15, "tick {k}: {got:?}");
            }
        }
        // Past the end of the run, its last current exactly.
        assert_eq!(c.at(3.5e-4), RUN[2]);
        assert_eq!(c.at(1.0), RUN[2]);
    }

    #[test]
    fn within_a_tick_the_current_is_the_straight_line() {
        let c = run(0);
        for (t, f, a, b) in [
            (0.5e-4, 0.5, BEFORE, RUN[0]),
            (2.25e-4, 0.25, RUN[1], RUN[2]),
        ] {
            let got = c.at(t);
            for i in 0..3 {
                let want = a[i] + (b[i] - a[i]) * f;
                assert!((got[i] - want).abs() < 1e-12, "t {t}: {got:?}");
            }
        }
    }

    #[test]
    fn before_the_run_its_start_is_held() {
        let c = run(10);
        assert_eq!(c.at(0.0), BEFORE);
        assert_eq!(c.at(10e-4), BEFORE);
        let empty = TickCurrents {
            after: &[],
            ..run(0)
        };
        assert_eq!(empty.at(5e-4), BEFORE);
    }

    #[test]
    fn a_run_split_in_two_gives_the_same_currents_to_the_bit() {
        // What the simulator does with its batches, against one run over
        // the whole recording: the first part ends on the value the second
        // starts from, and inside the second both agree.
        let whole = run(0);
        let first = TickCurrents {
            after: &RUN[..1],
            ..run(0)
        };
        let second = TickCurrents {
            tick_s: 1e-4,
            first: 1,
            before: RUN[0],
            after: &RUN[1..],
        };
        assert_eq!(first.at(1e-4), RUN[0]);
        assert_eq!(first.at(1e-4 * (1.0 + 1e-15)), RUN[0]);
        assert_eq!(second.at(1e-4), RUN[0]);
        for i in 0..=200 {
            let t = 1e-4 + i as f64 * 1e-6;
            assert_eq!(whole.at(t), second.at(t), "t {t}");
        }
    }
}
