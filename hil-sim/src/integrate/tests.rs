//! Tests of the integrators: measured convergence orders, stability limits,
//! stiff decay and event location.

use super::*;

/// x'' = −ω² x − 2ζω x', as a first-order system.
struct Oscillator {
    omega: f64,
    zeta: f64,
}

impl System<2> for Oscillator {
    fn derivative(&self, _t: f64, x: &[f64; 2]) -> [f64; 2] {
        let w = self.omega;
        [x[1], -w * w * x[0] - 2.0 * self.zeta * w * x[1]]
    }
}

/// Undamped oscillator from (1, 0): exact solution cos(ωt).
fn error_at<M: Method>(m: &M, dt: f64) -> f64 {
    let sys = Oscillator {
        omega: 2.0,
        zeta: 0.0,
    };
    let n = (1.0 / dt).round() as usize;
    let (mut t, mut x) = (0.0, [1.0, 0.0]);
    for _ in 0..n {
        x = m.step(&sys, t, &x, dt).unwrap();
        t += dt;
    }
    (x[0] - (2.0 * t).cos()).abs()
}

/// Slope of log(error) against log(dt) by least squares.
fn slope<M: Method>(m: &M, dts: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = dts
        .iter()
        .map(|&dt| (dt.ln(), error_at(m, dt).ln()))
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn rk4_converges_with_order_four() {
    let s = slope(&Rk4, &[0.1, 0.05, 0.025, 0.0125]);
    assert!((s - 4.0).abs() < 0.2, "measured order {s}");
}

#[test]
fn sdirk2_converges_with_order_two() {
    let s = slope(&Sdirk2::default(), &[0.01, 0.005, 0.0025, 0.00125]);
    assert!((s - 2.0).abs() < 0.1, "measured order {s}");
}

#[test]
fn rk4_refuses_steps_beyond_its_stability_limit() {
    let sys = Oscillator {
        omega: 1000.0,
        zeta: 0.0,
    };
    let x = [1.0, 0.0];
    let max = Rk4.max_step(&sys, 0.0, &x);
    // The estimate of ρ is an upper bound close to the true ω.
    assert!(max <= RK4_STABILITY_LIMIT / 1000.0 * (1.0 + 1e-6));
    assert!(max > 0.9 * RK4_STABILITY_LIMIT / 1000.0);
    assert!(Rk4.step(&sys, 0.0, &x, 0.99 * max).is_ok());
    match Rk4.step(&sys, 0.0, &x, 1.01 * max) {
        Err(Error::StepTooLarge { dt, max_dt, .. }) => assert!(dt > max_dt),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        Rk4.step(&sys, 0.0, &x, -1.0),
        Err(Error::InvalidStep { .. })
    ));
}

#[test]
fn sdirk2_damps_a_stiff_mode_at_its_largest_step() {
    // λ dt = −1e4: L-stability sends the stiff mode to zero, not to ±1.
    let sys = Oscillator {
        omega: 1e6,
        zeta: 1.0,
    };
    let m = Sdirk2::default();
    let mut x = [1.0, 0.0];
    let mut t = 0.0;
    for _ in 0..10 {
        x = m.step(&sys, t, &x, m.max_dt).unwrap();
        t += m.max_dt;
        assert!(x.iter().all(|v| v.is_finite()));
    }
    assert!(x[0].abs() < 1e-6, "{x:?}");
    assert!(matches!(
        m.step(&sys, 0.0, &x, 2.0 * m.max_dt),
        Err(Error::StepTooLarge { .. })
    ));
}

#[test]
fn spectral_radius_of_known_matrices() {
    let r = spectral_radius(&[[0.0, 1.0], [-1e6, 0.0]]);
    assert!((r / 1e3 - 1.0).abs() < 0.25, "{r}");
    assert!(r >= 1e3 * (1.0 - 1e-12));
    let d = spectral_radius(&[[-3.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]]);
    assert!((d - 3.0).abs() < 1e-12);
    assert_eq!(spectral_radius(&[[0.0, 1.0], [0.0, 0.0]]), 0.0);
}

#[test]
fn a_2x2_radius_is_its_largest_eigenvalue_to_rounding() {
    // Damped oscillators over nine decades of stiffness: a complex pair of
    // modulus ω below critical damping, two real roots above it, and the
    // double root at it.
    for k in 0..90 {
        let w2 = 10f64.powf(f64::from(k) / 10.0);
        let w = w2.sqrt();
        for zeta in [0.0, 0.01, 0.3, 1.0, 5.0] {
            let r = spectral_radius(&[[0.0, 1.0], [-w2, -2.0 * zeta * w]]);
            let expect = if zeta < 1.0 {
                w
            } else {
                w * (zeta + (zeta * zeta - 1.0).sqrt())
            };
            let close = if zeta == 1.0 { 1e-7 } else { 1e-12 };
            assert!(
                (r / expect - 1.0).abs() < close,
                "{w2} {zeta}: {r} against {expect}"
            );
        }
    }
    // Real eigenvalues of both signs, and a rotation.
    assert!((spectral_radius(&[[3.0, 1.0], [0.0, -5.0]]) - 5.0).abs() < 1e-15);
    assert!((spectral_radius(&[[0.0, -2.0], [2.0, 0.0]]) - 2.0).abs() < 1e-15);
    assert_eq!(
        spectral_radius(&[[f64::NAN, 0.0], [0.0, 1.0]]),
        f64::INFINITY
    );
    assert_eq!(
        spectral_radius(&[[f64::INFINITY, 0.0], [0.0, 1.0]]),
        f64::INFINITY
    );
}

#[test]
fn solve_small_systems() {
    let x = solve([[0.0, 2.0], [3.0, 1.0]], [4.0, 5.0]).unwrap();
    assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 2.0).abs() < 1e-15);
    assert_eq!(solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0]), None);
}

struct Drift;

impl System<1> for Drift {
    fn derivative(&self, _t: f64, _x: &[f64; 1]) -> [f64; 1] {
        [1.0]
    }
}

#[test]
fn events_are_located_inside_the_step() {
    let g = |_t: f64, x: &[f64; 1]| x[0] - 0.3;
    let never = |_t: f64, _x: &[f64; 1]| 1.0;
    let events: [EventFn<'_, 1>; 2] = [&never, &g];
    let a = advance(&Rk4, &Drift, 0.0, &[0.0], 1.0, &events).unwrap();
    let c = a.crossing.unwrap();
    assert_eq!(c.index, 1);
    assert!((c.t - 0.3).abs() < 1e-9 && c.t >= 0.3);
    assert_eq!(a.t, c.t);
    // No sign change: the full step.
    let b = advance(&Rk4, &Drift, 0.0, &[0.0], 0.2, &events).unwrap();
    assert_eq!((b.t, b.crossing), (0.2, None));
}

#[test]
fn integrator_by_name() {
    assert_eq!("rk4".parse::<Integrator>().unwrap(), Integrator::Rk4);
    assert!("euler".parse::<Integrator>().is_err());
    let i: Integrator = toml::from_str("method = \"sdirk2\"\nmax_dt = 0.002").unwrap();
    assert_eq!(i.name(), "sdirk2");
    assert_eq!(i.max_step(&Drift, 0.0, &[0.0]), 0.002);
}

#[test]
fn the_quick_bound_never_accepts_what_the_estimate_refuses() {
    use super::linalg::spectral_radius_at_most;
    // Jacobians of damped oscillators over nine decades of stiffness, and
    // bounds around their estimates: the quick answer is "at most" only
    // where the estimate is.
    for k in 0..90 {
        let w2 = 10f64.powf(f64::from(k) / 10.0);
        for zeta in [0.0, 0.01, 0.3, 1.0, 5.0] {
            let a = [[0.0, 1.0], [-w2, -2.0 * zeta * w2.sqrt()]];
            let r = spectral_radius(&a);
            for f in [0.5, 0.9, 0.999, 1.0, 1.001, 1.1, 2.0, 10.0, 1e3] {
                let bound = r * f;
                if spectral_radius_at_most(&a, bound) {
                    assert!(r <= bound * (1.0 + 1e-12), "{a:?} {r} {bound}");
                }
            }
            assert!(spectral_radius_at_most(&a, 2.0 * r), "{a:?}: {r}");
        }
    }
    assert!(spectral_radius_at_most(&[[0.0, 1.0], [0.0, 0.0]], 1.0));
    assert!(!spectral_radius_at_most(&[[0.0, 1.0], [-4.0, 0.0]], 1.0));
}
