//! One step with event detection: the first sign change of any event
//! function g(t, x) inside the step is located by bisection on the step
//! length, re-stepping from the same start state, so the located state is
//! exactly what the method gives for that shorter step.

use super::{Error, Method, System};

/// Bisection halvings used to locate an event: the crossing is resolved to
/// 2⁻⁴⁰ of the step.
const BISECTIONS: u32 = 40;

/// An event function g(t, x): an event happens where it changes sign.
pub type EventFn<'a, const N: usize> = &'a dyn Fn(f64, &[f64; N]) -> f64;

/// An event found inside a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Index of the event function that changed sign.
    pub index: usize,
    /// Time just after the crossing (s); the returned state is there.
    pub t: f64,
}

/// The result of [`advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance<const N: usize> {
    /// Time reached (s): the end of the step, or just after an event.
    pub t: f64,
    /// State at `t`.
    pub x: [f64; N],
    /// The first event inside the step, if any.
    pub crossing: Option<Crossing>,
}

fn changed(g0: f64, g1: f64) -> bool {
    (g0 < 0.0 && g1 >= 0.0) || (g0 > 0.0 && g1 <= 0.0)
}

/// One step of `dt` from (`t`, `x`), stopping just after the first sign
/// change of any of `events`. An event function that is exactly zero at the
/// start does not fire until it leaves zero and changes sign again.
pub fn advance<const N: usize, M: Method, S: System<N>>(
    method: &M,
    sys: &S,
    t: f64,
    x: &[f64; N],
    dt: f64,
    events: &[EventFn<'_, N>],
) -> Result<Advance<N>, Error> {
    let x1 = method.step(sys, t, x, dt)?;
    // Each event's value at the start is taken again when it is needed
    // rather than kept in a list: an event function is a subtraction, and
    // a list would be an allocation per step.
    let fired = |h: f64, y: &[f64; N]| events.iter().position(|g| changed(g(t, x), g(t + h, y)));
    let Some(mut index) = fired(dt, &x1) else {
        return Ok(Advance {
            t: t + dt,
            x: x1,
            crossing: None,
        });
    };
    let (mut lo, mut hi, mut x_hi) = (0.0, dt, x1);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        let xm = method.step(sys, t, x, mid)?;
        match fired(mid, &xm) {
            Some(i) => {
                hi = mid;
                x_hi = xm;
                index = i;
            }
            None => lo = mid,
        }
    }
    Ok(Advance {
        t: t + hi,
        x: x_hi,
        crossing: Some(Crossing { index, t: t + hi }),
    })
}
