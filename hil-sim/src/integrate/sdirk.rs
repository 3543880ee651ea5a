//! A two-stage, L-stable, stiffly accurate SDIRK method of order 2
//! (R. Alexander, SIAM J. Numer. Anal. 14, 1977), γ = 1 − 1/√2:
//!
//! ```text
//! Y1 = x + h γ f(t + γ h, Y1)
//! Y2 = x + h (1 − γ) k1 + h γ f(t + h, Y2),   k1 = (Y1 − x) / (h γ)
//! x(t + h) = Y2
//! ```
//!
//! L-stability damps the stiff modes (the end stops, State \[1\]) instead of
//! letting them ring as the trapezoidal rule would; each stage is one small
//! Newton solve with the system's Jacobian.

use super::{check_finite, check_step, linalg::solve, Error, Method, System};

/// Default largest step of [`Sdirk2`] (s). The method is stable for any
/// step; the limit keeps the Newton start (the previous state) close to the
/// solution across a snap-through, keeps the snap's timing resolved to a few
/// milliseconds, and is far below the 250 ms half period of the study's 2 Hz
/// square waves.
pub const SDIRK2_DEFAULT_MAX_DT: f64 = 0.01;

const GAMMA: f64 = 1.0 - std::f64::consts::FRAC_1_SQRT_2;

/// One stage equation Y = base + hγ f(tc, Y) of a step from `t0` of `dt`.
struct StageEq<'a, const N: usize> {
    tc: f64,
    base: &'a [f64; N],
    hg: f64,
    t0: f64,
    dt: f64,
}

/// The SDIRK2 method and its Newton settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct Sdirk2 {
    /// Largest accepted step (s); see [`SDIRK2_DEFAULT_MAX_DT`].
    pub max_dt: f64,
    /// Newton stops when every component's update is below this fraction of
    /// the size of the terms in its stage equation.
    pub newton_rtol: f64,
    /// Newton iterations allowed per stage.
    pub max_newton_iter: u32,
}

impl Default for Sdirk2 {
    fn default() -> Self {
        Sdirk2 {
            max_dt: SDIRK2_DEFAULT_MAX_DT,
            newton_rtol: 1e-10,
            max_newton_iter: 40,
        }
    }
}

impl Sdirk2 {
    /// Solves the stage equation `eq` by damped Newton from `guess`.
    fn stage<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        eq: &StageEq<'_, N>,
        guess: [f64; N],
    ) -> Result<[f64; N], Error> {
        let StageEq {
            tc,
            base,
            hg,
            t0,
            dt,
        } = *eq;
        let residual = |y: &[f64; N]| {
            let f = sys.derivative(tc, y);
            let mut r = [0.0; N];
            for i in 0..N {
                r[i] = y[i] - base[i] - hg * f[i];
            }
            r
        };
        // Each component is judged against the size of the terms its
        // residual is made of, |Y| + |base| + hγ Σ_j |J_ij Y_j|: at rest in
        // an equilibrium the residual is a difference of large, nearly equal
        // forces, and rounding in them is all that is left to converge.
        let scale = |y: &[f64; N], jf: &[[f64; N]; N]| {
            let mut s = [0.0; N];
            for i in 0..N {
                let coupled: f64 = (0..N).map(|j| (jf[i][j] * y[j]).abs()).sum();
                s[i] = y[i].abs() + base[i].abs() + hg.abs() * coupled + f64::MIN_POSITIVE;
            }
            s
        };
        let size =
            |r: &[f64; N], s: &[f64; N]| (0..N).map(|i| r[i].abs() / s[i]).fold(0.0f64, f64::max);
        let mut y = guess;
        let mut r = residual(&y);
        for _ in 0..self.max_newton_iter {
            let jf = sys.jacobian(tc, &y);
            let s = scale(&y, &jf);
            let mut a = [[0.0; N]; N];
            for i in 0..N {
                for j in 0..N {
                    a[i][j] = if i == j { 1.0 } else { 0.0 } - hg * jf[i][j];
                }
            }
            let neg_r = r.map(|v| -v);
            let delta = solve(a, neg_r).ok_or(Error::NewtonFailed { t: t0, dt })?;
            if size(&delta, &s) <= self.newton_rtol {
                for i in 0..N {
                    y[i] += delta[i];
                }
                return check_finite(y, t0 + dt);
            }
            // Damped update: halve until the residual does not grow, so a
            // kink (the end stops) cannot throw the iteration away.
            let r0 = size(&r, &s);
            let mut lambda = 1.0;
            loop {
                let mut next = y;
                for i in 0..N {
                    next[i] += lambda * delta[i];
                }
                let rn = residual(&next);
                if size(&rn, &s) <= r0 || lambda < 1e-3 {
                    y = next;
                    r = rn;
                    break;
                }
                lambda *= 0.5;
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFinite { t: t0 + dt });
            }
        }
        Err(Error::NewtonFailed { t: t0, dt })
    }
}

impl Method for Sdirk2 {
    fn name(&self) -> &'static str {
        "sdirk2"
    }

    fn order(&self) -> u32 {
        2
    }

    /// [`Sdirk2::max_dt`], whatever the state: the method is L-stable.
    fn max_step<const N: usize, S: System<N>>(&self, _sys: &S, _t: f64, _x: &[f64; N]) -> f64 {
        self.max_dt
    }

    /// One step; where Newton fails (a large step across a snap-through,
    /// where the stage equations have several solutions far from the
    /// start), the step is done as two half steps, down to
    /// 2^-[`MAX_SPLITS`] of it, before reporting [`Error::NewtonFailed`].
    fn step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
    ) -> Result<[f64; N], Error> {
        check_step(self.name(), dt, self.max_dt)?;
        self.split_step(sys, t, x, dt, 0)
    }
}

/// How many times [`Sdirk2`] may halve a step whose Newton iteration fails.
pub const MAX_SPLITS: u32 = 12;

impl Sdirk2 {
    fn split_step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
        depth: u32,
    ) -> Result<[f64; N], Error> {
        match self.single_step(sys, t, x, dt) {
            Err(Error::NewtonFailed { .. }) if depth < MAX_SPLITS => {
                let h = 0.5 * dt;
                let mid = self.split_step(sys, t, x, h, depth + 1)?;
                self.split_step(sys, t + h, &mid, h, depth + 1)
            }
            other => other,
        }
    }

    fn single_step<const N: usize, S: System<N>>(
        &self,
        sys: &S,
        t: f64,
        x: &[f64; N],
        dt: f64,
    ) -> Result<[f64; N], Error> {
        let hg = dt * GAMMA;
        let eq1 = StageEq {
            tc: t + GAMMA * dt,
            base: x,
            hg,
            t0: t,
            dt,
        };
        let y1 = self.stage(sys, &eq1, *x)?;
        let mut base = *x;
        for i in 0..N {
            // h (1 − γ) k1 with k1 = (Y1 − x) / (h γ).
            base[i] += (1.0 - GAMMA) / GAMMA * (y1[i] - x[i]);
        }
        // Extrapolate the stage for the Newton start.
        let mut guess = *x;
        for i in 0..N {
            guess[i] += (y1[i] - x[i]) / GAMMA;
        }
        let eq2 = StageEq {
            tc: t + dt,
            base: &base,
            hg,
            t0: t,
            dt,
        };
        let y2 = match self.stage(sys, &eq2, guess) {
            Ok(y) => y,
            Err(_) => self.stage(sys, &eq2, y1)?,
        };
        check_finite(y2, t + dt)
    }
}
