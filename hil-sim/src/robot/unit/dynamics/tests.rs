//! Tests of the unit's dynamics: switching sequences, holding, damping,
//! finiteness at the extremes and the snap event.

use super::*;
use crate::integrate::{Rk4, Sdirk2};
use crate::robot::unit::threshold::{quasi_static, step};

const Y: [f64; 2] = [0.0, 1.0];

/// One step of some method, as a closure.
type StepFn<'a> = &'a dyn Fn(f64, &[f64; 2], f64) -> [f64; 2];

fn ramp(t: f64, t_ramp: f64, b_max: f64) -> f64 {
    b_max * (t / t_ramp).min(1.0)
}

/// The study's sequence (physics.md §3.1): +By 0 → 30 mT in 0.75 s, back to
/// zero, then 0 → −30 mT.
#[test]
fn ys_switches_with_the_study_ramps_and_holds_at_zero() {
    let u = Unit::ys();
    let m = Sdirk2::default();
    let on = simulate(&u, &m, UnitState::at_rest(0.0), 0.75, 1e-3, |t| {
        [0.0, ramp(t, 0.75, 0.030)]
    })
    .unwrap();
    assert_eq!(on.snaps.len(), 1);
    assert_eq!(on.snaps[0].1.to, Phase::Open);
    // The snap happens during the ramp, where the field passes the
    // quasi-static threshold (up to the damping's lag).
    let fwd = quasi_static(&u, Y).unwrap().forward_t;
    let b_snap = ramp(on.snaps[0].0, 0.75, 0.030);
    assert!(b_snap >= fwd && b_snap < fwd + 0.002, "{b_snap} vs {fwd}");

    let end = on.samples.last().unwrap().state;
    let hold = simulate(&u, &m, end, 1.0, 1e-3, |_| [0.0, 0.0]).unwrap();
    assert!(hold.snaps.is_empty());
    let rest = hold.samples.last().unwrap().state;
    assert!((rest.theta_a - u.open_angle().unwrap()).abs() < 1e-3);

    let off = simulate(&u, &m, rest, 0.75, 1e-3, |t| [0.0, ramp(t, 0.75, -0.030)]).unwrap();
    assert_eq!(off.snaps.len(), 1);
    assert_eq!(off.snaps[0].1.to, Phase::Closed);
}

#[test]
fn xs_switches_under_bx_and_ignores_by() {
    let u = Unit::xs();
    let m = Sdirk2::default();
    let by = simulate(&u, &m, UnitState::at_rest(0.0), 0.75, 1e-3, |t| {
        [0.0, ramp(t, 0.75, 0.025)]
    })
    .unwrap();
    assert!(by.snaps.is_empty());
    let bx = simulate(&u, &m, UnitState::at_rest(0.0), 0.75, 1e-3, |t| {
        [ramp(t, 0.75, 0.030), 0.0]
    })
    .unwrap();
    assert_eq!(bx.snaps.len(), 1);
}

#[test]
fn back_needs_more_field_than_forward() {
    let t = quasi_static(&Unit::ys(), Y).unwrap();
    assert!(t.back_t > t.forward_t, "{t:?}");
    let s = step(&Unit::ys(), Y).unwrap();
    // A step can switch with less field than a slow ramp, never more.
    assert!(s.forward_t < t.forward_t && s.back_t < t.back_t, "{s:?}");
}

#[test]
fn ten_millitesla_switches_neither_state() {
    let u = Unit::ys();
    let m = Sdirk2::default();
    // Applied at once, the harshest way, in both directions, from both states.
    for b in [0.010, -0.010] {
        for start in [0.0, u.open_angle().unwrap()] {
            let tr = simulate(&u, &m, UnitState::at_rest(start), 0.5, 5e-4, |_| [0.0, b]).unwrap();
            assert!(tr.snaps.is_empty(), "B = {b}, from {start}");
        }
    }
    // Whereas 24 mT applied at once does switch both ways.
    let on = simulate(&u, &m, UnitState::at_rest(0.0), 0.2, 5e-4, |_| [0.0, 0.024]).unwrap();
    assert_eq!(on.snaps.len(), 1);
    let from = UnitState::at_rest(u.open_angle().unwrap());
    let off = simulate(&u, &m, from, 0.2, 5e-4, |_| [0.0, -0.024]).unwrap();
    assert_eq!(off.snaps.len(), 1);
}

#[test]
fn damping_decays_energy_and_none_conserves_it() {
    // Inside the State [1] well, clear of the stops (whose kink would
    // spoil RK4's accuracy and so the conservation check).
    let mut u = Unit::ys();
    let start = UnitState {
        theta_a: u.open_angle().unwrap() - 0.1,
        omega: 0.0,
    };
    let run = |u: &Unit| {
        let ode = UnitOde {
            unit: u,
            field: |_| [0.0, 0.0],
            q_ext: 0.0,
        };
        let (mut t, mut x) = (0.0, start.to_array());
        let mut energies = vec![mechanical_energy(u, start)];
        for _ in 0..2000 {
            x = Rk4.step(&ode, t, &x, 2e-6).unwrap();
            t += 2e-6;
            energies.push(mechanical_energy(u, UnitState::from_array(x)));
        }
        energies
    };
    let damped = run(&u);
    assert!(damped.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-12)));
    // The excess over the well's bottom decays.
    let bottom = u.energy(u.open_angle().unwrap()).total;
    assert!(*damped.last().unwrap() - bottom < 0.5 * (damped[0] - bottom));
    u.params.damping = 0.0;
    let free = run(&u);
    let drift = free.iter().map(|e| (e - free[0]).abs()).fold(0.0, f64::max);
    assert!(drift < 1e-8 * free[0], "{drift}");
}

#[test]
fn finite_at_every_extreme() {
    let u = Unit::ys();
    let m = Sdirk2::default();
    let limit = 0.030;
    for start in [0.0, FRAC_PI_2, u.barrier().unwrap()] {
        for b in [[0.0, limit], [0.0, -limit], [limit, limit], [-limit, 0.0]] {
            // The largest step the implicit method accepts.
            let tr = simulate(&u, &m, UnitState::at_rest(start), 0.3, m.max_dt, |_| b)
                .unwrap_or_else(|e| panic!("from {start} under {b:?}: {e}"));
            for s in &tr.samples {
                assert!(s.state.theta_a.is_finite() && s.state.omega.is_finite());
                // The stops hold θa within a fraction of a degree of its range.
                assert!(s.state.theta_a > -0.02 && s.state.theta_a < FRAC_PI_2 + 0.02);
            }
        }
    }
}

#[test]
fn explicit_method_refuses_a_stiff_step() {
    let u = Unit::ys();
    let ode = UnitOde {
        unit: &u,
        field: |_| [0.0, 0.0],
        q_ext: 0.0,
    };
    // Pressed into the stop the unit is stiffest.
    let x = [-0.001, 0.0];
    let max = Rk4.max_step(&ode, 0.0, &x);
    assert!(max.is_finite() && max < 1e-3);
    assert!(Rk4.step(&ode, 0.0, &x, 0.9 * max).is_ok());
    assert!(Rk4.step(&ode, 0.0, &x, 1.1 * max).is_err());
    assert!(Sdirk2::default().step(&ode, 0.0, &x, 1e-2).is_ok());
}

#[test]
fn snap_is_located_at_the_tracker_level() {
    let u = Unit::ys();
    let tr = simulate(
        &u,
        &Sdirk2::default(),
        UnitState::at_rest(0.0),
        0.1,
        5e-3,
        |_| [0.0, 0.024],
    )
    .unwrap();
    let (t_snap, snap) = tr.snaps[0];
    assert_eq!((snap.from, snap.to), (Phase::Closed, Phase::Open));
    let tracker = PhaseTracker::new(&u, 0.0);
    let at = tr.samples.iter().find(|s| s.t == t_snap).unwrap();
    // Located well inside the 5 ms step: θa is just past the level.
    assert!(at.state.theta_a >= tracker.level());
    assert!(
        at.state.theta_a - tracker.level() < 1e-6,
        "{}",
        at.state.theta_a
    );
}

#[test]
fn unit_convergence_orders() {
    // A nonlinear oscillation in the State [1] well, clear of the stops.
    let mut u = Unit::ys();
    u.params.damping *= 0.2;
    let ode = UnitOde {
        unit: &u,
        field: |_| [0.0, 0.005],
        q_ext: 0.0,
    };
    let x0 = [u.open_angle().unwrap() - 0.1, 0.0];
    let t_end = 4e-3;
    let solve = |m: StepFn<'_>, dt: f64| {
        let n = (t_end / dt).round() as usize;
        let (mut t, mut x) = (0.0, x0);
        for _ in 0..n {
            x = m(t, &x, dt);
            t += dt;
        }
        x[0]
    };
    let rk4 = |t: f64, x: &[f64; 2], dt: f64| Rk4.step(&ode, t, x, dt).unwrap();
    let sd = Sdirk2::default();
    let sdirk = |t: f64, x: &[f64; 2], dt: f64| sd.step(&ode, t, x, dt).unwrap();
    let reference = solve(&rk4, 1e-7);
    let order = |m: StepFn<'_>, dt: f64| {
        let e1 = (solve(m, dt) - reference).abs();
        let e2 = (solve(m, dt / 2.0) - reference).abs();
        (e1 / e2).log2()
    };
    let p4 = order(&rk4, 4e-5);
    let p2 = order(&sdirk, 2e-5);
    assert!((p4 - 4.0).abs() < 0.3, "rk4 order {p4}");
    assert!((p2 - 2.0).abs() < 0.2, "sdirk2 order {p2}");
}

#[test]
fn the_rows_inertia_keeps_energy_in_the_closed_well() {
    // Undamped swing about the tilt By = 10 mT holds (9°), where the rows'
    // m Lx² cos² θa is six times the facets' spin: energy U − m_net · B +
    // ½ I(θa) ω² is kept only with the centripetal term of I(θa).
    let mut u = Unit::ys();
    u.params.damping = 0.0;
    let b = [0.0, 0.010];
    let ode = UnitOde {
        unit: &u,
        field: |_| b,
        q_ext: 0.0,
    };
    let h = |s: UnitState| {
        let n = u.net_moment(s.theta_a);
        mechanical_energy(&u, s) - (n[0] * b[0] + n[1] * b[1])
    };
    let start = UnitState::at_rest(0.28);
    let (mut t, mut x) = (0.0, start.to_array());
    let (mut lowest, mut drift) = (f64::INFINITY, 0.0f64);
    for _ in 0..20_000 {
        x = Rk4.step(&ode, t, &x, 1e-6).unwrap();
        t += 1e-6;
        lowest = lowest.min(x[0]);
        drift = drift.max((h(UnitState::from_array(x)) - h(start)).abs());
    }
    assert!(lowest > 0.0, "the swing stays off the stop: {lowest}");
    assert!(lowest < 0.1, "it swings through the well: {lowest}");
    assert!(drift < 1e-9 * h(start).abs(), "{drift} of {}", h(start));
}

#[test]
fn the_jacobian_is_the_accelerations_derivative() {
    let u = Unit::ys();
    for (theta, omega, b) in [
        (0.1, 0.0, [0.0, 0.01]),
        (0.3, 40.0, [0.005, -0.02]),
        (1.2, -80.0, [0.0, 0.024]),
        (u.open_angle().unwrap(), 15.0, [-0.01, 0.0]),
    ] {
        let s = UnitState {
            theta_a: theta,
            omega,
        };
        let row = acceleration_jacobian(&u, s, b);
        let (dt, dw) = (1e-6, 1e-4);
        let at = |th: f64, w: f64| {
            acceleration(
                &u,
                UnitState {
                    theta_a: th,
                    omega: w,
                },
                b,
                0.0,
            )
        };
        let want = [
            (at(theta + dt, omega) - at(theta - dt, omega)) / (2.0 * dt),
            (at(theta, omega + dw) - at(theta, omega - dw)) / (2.0 * dw),
        ];
        for (got, want) in row.iter().zip(want) {
            assert!(
                (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                "at {theta} rad, {omega} rad/s: {row:?} against {want:?}"
            );
        }
    }
}

#[test]
fn the_default_damping_is_critical_about_the_open_state() {
    // From the linearisation at rest, θa'' = a (θa − θ) + b θa': the
    // damping ratio is −b / (2 √−a).
    let u = Unit::ys();
    let zeta = |theta: f64| {
        let [a, b] = acceleration_jacobian(&u, UnitState::at_rest(theta), [0.0, 0.0]);
        -b / (2.0 * (-a).sqrt())
    };
    let open = zeta(u.open_angle().unwrap());
    assert!((open - 1.0).abs() < 1e-9, "State [1]: {open}");
    // The closed state, with the rows' seven-fold inertia, is underdamped.
    let closed = zeta(0.0);
    assert!((0.3..0.4).contains(&closed), "State [0]: {closed}");
}
