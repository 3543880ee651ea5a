//! Time integrators for the robot models, generic over a small state vector
//! `[f64; N]` so the same methods step the unit's tilt angle and the world's
//! rigid-body equations.
//!
//! - [`Rk4`]: classical explicit Runge–Kutta, order 4, fixed step. Cheap and
//!   accurate while the step is well inside its stability region; it refuses
//!   a step beyond [`RK4_STABILITY_LIMIT`] / ρ(J), ρ the spectral radius of
//!   the Jacobian at the step's start, with [`Error::StepTooLarge`].
//! - [`Sdirk2`]: two-stage singly diagonally implicit Runge–Kutta (Alexander),
//!   order 2, L-stable and stiffly accurate, with Newton on the N×N stage
//!   equations. It stays stable in the stiff State \[1\], on the end stops and
//!   through snap-through; its largest accepted step is a setting
//!   ([`Sdirk2::max_dt`], default [`SDIRK2_DEFAULT_MAX_DT`]).
//! - [`advance`]: one step with event detection; a sign change of an event
//!   function inside the step is located by bisection on the step length.
//!
//! Every step checks that the new state is finite ([`Error::NonFinite`]).

mod event;
mod linalg;
mod rk4;
mod sdirk;

pub use event::{advance, Advance, Crossing, EventFn};
pub use linalg::{axpy, solve, spectral_radius};
pub use rk4::{Rk4, RK4_STABILITY_LIMIT};
pub use sdirk::{Sdirk2, MAX_SPLITS, SDIRK2_DEFAULT_MAX_DT};

/// A system of first-order ODEs x' = f(t, x) in N variables.
pub trait System<const N: usize> {
    /// The derivative f(t, x).
    fn derivative(&self, t: f64, x: &[f64; N]) -> [f64; N];

    /// The Jacobian ∂f/∂x, row i holding ∂f_i/∂x_j. The default uses
    /// central differences; systems with an analytic Jacobian override it.
    fn jacobian(&self, t: f64, x: &[f64; N]) -> [[f64; N]; N] {
        let mut jac = [[0.0; N]; N];
        for j in 0..N {
            let h = f64::EPSILON.cbrt() * x[j].abs().max(1.0);
            let (mut xp, mut xm) = (*x, *x);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (self.derivative(t, &xp), self.derivative(t, &xm));
            for i in 0..N {
                jac[i][j] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        jac
    }

    /// The derivative and the Jacobian at one point, as the two calls give
    /// them; a system whose two share work (the tilt angle's trigonometry)
    /// overrides it, so that a method needing both pays once.
    fn derivative_and_jacobian(&self, t: f64, x: &[f64; N]) -> ([f64; N], [[f64; N]; N]) {
        (self.derivative(t, x), self.jacobian(t, x))
    }
}

/// Why a step was refused or failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The step is beyond the largest the method accepts here.
    #[error("{method}: step {dt:e} s exceeds the largest accepted step {max_dt:e} s")]
    StepTooLarge {
        /// The method's name.
        method: &'static str,
        /// The step asked for (s).
        dt: f64,
        /// The largest step accepted from this state (s).
        max_dt: f64,
    },
    /// The step is not a positive finite number.
    #[error("step {dt} s is not a positive finite number")]
    InvalidStep {
        /// The step asked for (s).
        dt: f64,
    },
    /// The implicit stage equations did not converge.
    #[error("Newton iteration did not converge at t = {t} s (step {dt:e} s)")]
    NewtonFailed {
        /// Start of the step (s).
        t: f64,
        /// The step (s).
        dt: f64,
    },
    /// The state became infinite or NaN.
    #[error("state is not finite at t = {t} s")]
    NonFinite {
        /// End of the step (s).
        t: f64,
    },
}

/// A one-step integration method.
pub trait Method {
    /// Short name, as scenes spell it.
    fn name(&self) -> &'static str;

    /// Order of accuracy of the global error.
    fn order(&self) -> u32;

    /// The largest step accepted from state `x` at time `t` (s).
    fn max_step<const N: usize, S: System<N>>(&self, sys: &S, t: f64, x: &[f64; N]) -> f64;

    /// One step of length `dt` from `x` at `t`.
    fn step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
    ) -> Result<[f64; N], Error>;
}

/// A method chosen by name, as a scene file names its integrator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Integrator {
    /// [`Rk4`].
    Rk4,
    /// [`Sdirk2`] with its settings.
    Sdirk2(#[serde(default)] Sdirk2),
}

impl Default for Integrator {
    /// The stiff-safe method: scenes with snap-through need it.
    fn default() -> Self {
        Integrator::Sdirk2(Sdirk2::default())
    }
}

impl std::str::FromStr for Integrator {
    type Err = String;

    /// `rk4` or `sdirk2` (with default settings).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rk4" => Ok(Integrator::Rk4),
            "sdirk2" => Ok(Integrator::Sdirk2(Sdirk2::default())),
            _ => Err(format!("unknown integrator `{s}` (expected rk4 or sdirk2)")),
        }
    }
}

impl Method for Integrator {
    fn name(&self) -> &'static str {
        match self {
            Integrator::Rk4 => Rk4.name(),
            Integrator::Sdirk2(m) => m.name(),
        }
    }

    fn order(&self) -> u32 {
        match self {
            Integrator::Rk4 => Rk4.order(),
            Integrator::Sdirk2(m) => m.order(),
        }
    }

    fn max_step<const N: usize, S: System<N>>(&self, sys: &S, t: f64, x: &[f64; N]) -> f64 {
        match self {
            Integrator::Rk4 => Rk4.max_step(sys, t, x),
            Integrator::Sdirk2(m) => m.max_step(sys, t, x),
        }
    }

    fn step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
    ) -> Result<[f64; N], Error> {
        match self {
            Integrator::Rk4 => Rk4.step(sys, t, x, dt),
            Integrator::Sdirk2(m) => m.step(sys, t, x, dt),
        }
    }
}

/// Checks a requested step against the method's limit.
fn check_step(method: &'static str, dt: f64, max_dt: f64) -> Result<(), Error> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::InvalidStep { dt });
    }
    if dt > max_dt {
        return Err(Error::StepTooLarge { method, dt, max_dt });
    }
    Ok(())
}

/// Checks that a new state is finite.
fn check_finite<const N: usize>(x: [f64; N], t: f64) -> Result<[f64; N], Error> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(Error::NonFinite { t })
    }
}

#[cfg(test)]
mod tests;
