//! How long a run took: wall-clock time, and the CPU time of the thread
//! that ran it.
//!
//! The real-time factors of the table are taken from CPU time. On a shared
//! machine wall time counts whatever else runs (the same row moved by a
//! factor of five between runs), while a single-threaded run's CPU time is
//! what it costs on one core; wall time is kept beside it.

use std::time::Instant;

use nix::time::{clock_gettime, ClockId};

/// CPU time consumed by the calling thread so far (s).
pub fn thread_cpu_s() -> f64 {
    // The thread CPU clock exists on every Linux; should it fail, the run
    // reports NaN CPU time, and its row an rtf of zero.
    clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID)
        .map(|t| t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
        .unwrap_or(f64::NAN)
}

/// A running measurement.
#[derive(Debug, Clone, Copy)]
pub struct Stopwatch {
    wall: Instant,
    cpu_s: f64,
}

/// What a [`Stopwatch`] measured.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Elapsed {
    /// Wall-clock time (s).
    pub wall_s: f64,
    /// CPU time of the measuring thread (s).
    pub cpu_s: f64,
}

impl Stopwatch {
    /// Starts measuring on the calling thread.
    pub fn start() -> Stopwatch {
        Stopwatch {
            wall: Instant::now(),
            cpu_s: thread_cpu_s(),
        }
    }

    /// Time since [`Stopwatch::start`]; call it on the same thread.
    pub fn elapsed(&self) -> Elapsed {
        Elapsed {
            wall_s: self.wall.elapsed().as_secs_f64(),
            cpu_s: thread_cpu_s() - self.cpu_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_counts_work_and_not_sleep() {
        let w = Stopwatch::start();
        std::thread::sleep(std::time::Duration::from_millis(30));
        let slept = w.elapsed();
        assert!(slept.wall_s >= 0.03, "{slept:?}");
        assert!(slept.cpu_s < slept.wall_s, "{slept:?}");
        let w = Stopwatch::start();
        let mut x = 1.0f64;
        for i in 0..2_000_000 {
            x = std::hint::black_box(x * 1.000_000_1 + f64::from(i % 3));
        }
        assert!(x.is_finite());
        assert!(w.elapsed().cpu_s > 0.0);
    }
}
