//! The classical explicit Runge–Kutta method of order 4.

use super::linalg::{axpy, spectral_radius, spectral_radius_at_most};
use super::{check_finite, check_step, Error, Method, System};

/// Largest accepted |λ| dt for [`Rk4`], λ the Jacobian's eigenvalue of
/// largest modulus. RK4's stability region reaches 2.785 on the negative real
/// axis and 2.828 on the imaginary axis; 2.5 stays inside both with margin
/// for the estimate of λ and for λ changing within the step.
pub const RK4_STABILITY_LIMIT: f64 = 2.5;

/// The largest step [`Rk4`] accepts where the Jacobian is `jac`.
fn limit<const N: usize>(jac: &[[f64; N]; N]) -> f64 {
    let rho = spectral_radius(jac);
    if rho == 0.0 {
        f64::INFINITY
    } else {
        RK4_STABILITY_LIMIT / rho
    }
}

/// Classical RK4 with a fixed step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rk4;

impl Method for Rk4 {
    fn name(&self) -> &'static str {
        "rk4"
    }

    fn order(&self) -> u32 {
        4
    }

    /// [`RK4_STABILITY_LIMIT`] / ρ(J(t, x)).
    fn max_step<const N: usize, S: System<N>>(&self, sys: &S, t: f64, x: &[f64; N]) -> f64 {
        limit(&sys.jacobian(t, x))
    }

    fn step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
    ) -> Result<[f64; N], Error> {
        // The first stage's slope and the stability check's Jacobian come
        // from one evaluation.
        let (k1, jac) = sys.derivative_and_jacobian(t, x);
        check_step(self.name(), dt, f64::INFINITY)?;
        // Most steps are well inside the limit, which a few squarings of
        // the Jacobian show; the estimate itself only near it.
        if !spectral_radius_at_most(&jac, RK4_STABILITY_LIMIT / dt) {
            check_step(self.name(), dt, limit(&jac))?;
        }
        let k2 = sys.derivative(t + 0.5 * dt, &axpy(x, &k1, 0.5 * dt));
        let k3 = sys.derivative(t + 0.5 * dt, &axpy(x, &k2, 0.5 * dt));
        let k4 = sys.derivative(t + dt, &axpy(x, &k3, dt));
        let mut out = *x;
        for i in 0..N {
            out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        check_finite(out, t + dt)
    }
}
