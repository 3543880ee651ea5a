//! Numerical stability at the extremes: the unit near both end stops, the
//! study's parameter sweeps and beyond, every field at its limits, time
//! steps from tiny to past the largest accepted, 10^9 firmware ticks and
//! 10^6 s of the coil plant. Nothing here may produce NaN or infinity, and
//! energy may only grow by what the field puts in.

use std::f64::consts::FRAC_PI_2;

use helmsman_firmware::sequencer::{Sequencer, Step};
use helmsman_firmware::waveform::Generator;
use helmsman_protocol::{Segment, Waveform};
use helmsman_sim::coil::{FieldModel, Rig};
use helmsman_sim::integrate::{self, Integrator, Method, Rk4, Sdirk2, System};
use helmsman_sim::robot::unit::dynamics::{mechanical_energy, simulate, UnitOde, UnitState};
use helmsman_sim::robot::unit::{Magnetisation, Unit, UnitParams};
use helmsman_sim::robot::world::{StepError, World, MAX_STEP_S};
use helmsman_sim::scene::Scene;

const METHODS: [Integrator; 2] = [
    Integrator::Rk4,
    Integrator::Sdirk2(Sdirk2 {
        max_dt: integrate::SDIRK2_DEFAULT_MAX_DT,
        newton_rtol: 1e-10,
        max_newton_iter: 40,
    }),
];

/// θa values at and around both ends of the model's range (rad).
fn theta_grid() -> Vec<f64> {
    let mut g = vec![0.0, -1e-3, FRAC_PI_2, FRAC_PI_2 + 1e-3];
    for e in [1e-300, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 1e-2] {
        g.push(e);
        g.push(FRAC_PI_2 - e);
    }
    g
}

/// `H = E_mech − m_net·b`, which a constant field and damping can only lower.
fn zeeman_energy(unit: &Unit, s: UnitState, b: [f64; 2]) -> f64 {
    let m = unit.net_moment(s.theta_a);
    mechanical_energy(unit, s) - (m[0] * b[0] + m[1] * b[1])
}

/// Runs `unit` from `start` under the constant body field `b` and checks
/// every sample: finite, inside the stops' reach, H never above its start.
fn check_run(unit: &Unit, method: &Integrator, start: UnitState, b: [f64; 2], t: f64, dt: f64) {
    let trace = simulate(unit, method, start, t, dt, |_| b)
        .unwrap_or_else(|e| panic!("{}: {start:?} under {b:?}: {e}", method.name()));
    let h0 = zeeman_energy(unit, start, b);
    // Rounding of the energy terms, relative to the largest of them.
    let slack = 1e-9 * (h0.abs() + unit.energy(FRAC_PI_2).total.abs()) + 1e-18;
    for s in &trace.samples {
        let st = s.state;
        assert!(st.theta_a.is_finite() && st.omega.is_finite(), "{st:?}");
        assert!(
            (-0.2..FRAC_PI_2 + 0.2).contains(&st.theta_a),
            "{}: θa {} left the stops' reach",
            method.name(),
            st.theta_a
        );
        let h = zeeman_energy(unit, st, b);
        assert!(
            h <= h0 + slack,
            "{}: energy grew from {h0:e} to {h:e} at t = {} (start {start:?}, b {b:?})",
            method.name(),
            s.t
        );
    }
}

#[test]
fn tilt_near_closed_and_open_ends_stays_finite_and_loses_energy() {
    let unit = Unit::ys();
    for theta in theta_grid() {
        let e = unit.energy(theta);
        for v in [e.total, unit.denergy(theta), unit.d2energy(theta)] {
            assert!(v.is_finite(), "θa {theta}: {v}");
        }
        for omega in [0.0, 20.0, -20.0] {
            for m in &METHODS {
                check_run(
                    &unit,
                    m,
                    UnitState {
                        theta_a: theta,
                        omega,
                    },
                    [0.0, 0.0],
                    0.02,
                    5e-5,
                );
            }
        }
    }
}

/// A YS unit with hinge length `lc` and width `lt` (m), dynamics rederived.
fn unit_with(lc: f64, lt: f64) -> Unit {
    let p = UnitParams {
        lc_m: lc,
        lt_m: lt,
        ..UnitParams::default()
    };
    Unit {
        params: p
            .with_derived_dynamics()
            .with_damping_ratio(helmsman_sim::robot::unit::params::DEFAULT_DAMPING_RATIO),
        magnetisation: Magnetisation::ys(),
    }
}

#[test]
fn hinge_sweeps_to_their_ends_and_beyond_stay_stable() {
    // The study sweeps Lc 0.1..0.7 mm and Lt 0.3..1.5 mm; a decade beyond
    // each end too.
    let lcs = [0.01e-3, 0.1e-3, 0.7e-3, 7e-3];
    let lts = [0.03e-3, 0.3e-3, 1.5e-3, 15e-3];
    for lc in lcs {
        for lt in lts {
            let unit = unit_with(lc, lt);
            for theta in [0.0, 1e-9, FRAC_PI_2 - 1e-9, FRAC_PI_2] {
                assert!(unit.energy(theta).total.is_finite(), "Lc {lc} Lt {lt}");
                assert!(unit.d2energy(theta).is_finite(), "Lc {lc} Lt {lt}");
            }
            for by in [-0.030, 0.0, 0.030] {
                for start in [0.0, FRAC_PI_2 - 1e-3] {
                    check_run(
                        &unit,
                        &METHODS[1],
                        UnitState::at_rest(start),
                        [0.0, by],
                        0.05,
                        1e-4,
                    );
                }
            }
        }
    }
}

fn crawl_scene(state: &str) -> Scene {
    Scene::from_toml(&format!(
        "name = \"limits\"\nmodels = [\"robot\", \"friction\"]\nfield_model = \"exact\"\n\
         [[robot]]\npreset = \"ys\"\nstate = \"{state}\"\nposition_mm = [20.0, 10.0]\n"
    ))
    .unwrap()
}

/// [`crawl_scene`] with the body's in-plane inertia.
fn inertial_crawl_scene(state: &str) -> Scene {
    let mut scene = crawl_scene(state);
    scene.friction.inertia = true;
    scene
}

/// Every combination of each axis at −limit, 0 and +limit (mT).
fn limit_combinations() -> Vec<[f64; 3]> {
    let limits = helmsman_protocol::limits::FIELD_LIMIT_MT.map(f64::from);
    let levels = [-1.0, 0.0, 1.0];
    let mut all = Vec::new();
    for sx in levels {
        for sy in levels {
            for sz in levels {
                all.push([sx * limits[0], sy * limits[1], sz * limits[2]]);
            }
        }
    }
    all
}

/// Module 0 of `world` is finite and θa within reach of the stops.
fn assert_sane(world: &World, what: &str) {
    let m = &world.modules[0];
    let all = [m.tilt.theta_a, m.tilt.omega, m.pose.x, m.pose.y, m.pose.psi];
    assert!(all.iter().all(|v| v.is_finite()), "{what}: {all:?}");
    assert!(
        (-0.05..FRAC_PI_2 + 0.05).contains(&m.tilt.theta_a),
        "{what}: θa {} beyond the stops",
        m.tilt.theta_a
    );
}

#[test]
fn every_field_at_its_limits_and_their_combinations_stays_finite() {
    let rig = Rig::default();
    for state in ["0", "1"] {
        for mt in limit_combinations() {
            let currents = rig.currents_for_mt(mt);
            // The exact map at the workspace's corner is finite too.
            let corner = rig.field_t(currents, [0.06, 0.04, 0.02], FieldModel::Exact);
            assert!(corner.iter().all(|v| v.is_finite()), "{mt:?}");
            for scene in [crawl_scene(state), inertial_crawl_scene(state)] {
                let what = format!("{mt:?} from [{state}], inertia {}", scene.friction.inertia);
                let mut world = World::from_scene(&scene).unwrap();
                world
                    .step(0.03, &|p| rig.field_t(currents, p, FieldModel::Exact))
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_sane(&world, &what);
                // The body's velocity stays within what its extension can
                // give it: a few m/s at the most.
                let v = world.modules[0].velocity;
                assert!(v[0].hypot(v[1]) < 10.0, "{what}: velocity {v:?}");
            }
        }
    }
}

#[test]
fn steps_from_tiny_to_the_largest_accepted_and_a_clear_error_past_it() {
    let unit = Unit::ys();
    // The stiff open state on its stop: the worst case for RK4.
    let x = [FRAC_PI_2 + 1e-3, 0.0];
    let ode = UnitOde {
        unit: &unit,
        field: |_| [0.0, 0.025],
        q_ext: 0.0,
    };
    for m in &METHODS {
        let max = m.max_step(&ode, 0.0, &x);
        assert!(max.is_finite() && max > 0.0, "{}: {max}", m.name());
        for dt in [1e-12, 1e-9, 1e-6, 0.5 * max, max] {
            let y = m
                .step(&ode, 0.0, &x, dt)
                .unwrap_or_else(|e| panic!("{} at {dt:e}: {e}", m.name()));
            assert!(y.iter().all(|v| v.is_finite()));
        }
        match m.step(&ode, 0.0, &x, 1.5 * max) {
            Err(integrate::Error::StepTooLarge { dt, max_dt, .. }) => {
                assert_eq!((dt, max_dt), (1.5 * max, max))
            }
            other => panic!("{} past its limit: {other:?}", m.name()),
        }
        for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                m.step(&ode, 0.0, &x, bad),
                Err(integrate::Error::InvalidStep { .. })
            ));
        }
    }
    // The tiniest step is the Euler step to first order (the next term is
    // h c / 2I relative, about 1e-8 here).
    let y = Rk4.step(&ode, 0.0, &x, 1e-12).unwrap();
    let f = ode.derivative(0.0, &x);
    assert!((y[1] - x[1] - 1e-12 * f[1]).abs() <= 1e-6 * (1e-12 * f[1]).abs());

    // The world: its own limit, then the integrator's, each a clear error.
    let rig = Rig::default();
    let field = |p: [f64; 3]| rig.field_t([0.0, 5.0, 0.0], p, FieldModel::Exact);
    let mut world = World::from_scene(&crawl_scene("0")).unwrap();
    world.step(1e-9, &field).unwrap();
    assert!(matches!(
        world.step(2.0 * MAX_STEP_S, &field),
        Err(StepError::StepTooLarge { .. })
    ));
    assert!(matches!(
        world.step(f64::NAN, &field),
        Err(StepError::InvalidStep(_))
    ));
    // A scene cannot ask for a step longer than sdirk2 accepts (the scene
    // is refused at load); a world given one still refuses the step.
    let mut coarse = crawl_scene("1");
    coarse.dt_s = 0.5;
    assert!(World::from_scene(&coarse).is_err());
    let mut world = World::from_scene(&crawl_scene("1")).unwrap();
    world.dt = 0.5;
    assert!(matches!(
        world.step(0.5, &field),
        Err(StepError::Integrator {
            source: integrate::Error::StepTooLarge { .. },
            ..
        })
    ));
}

#[test]
fn a_billion_firmware_ticks_keep_exact_phase_and_edges() {
    const TICK_HZ: u32 = 10_000;
    const N: u64 = 1_000_000_000;
    // Sine: the engine's value at tick 10^9 against the exact phase, taken
    // in integer arithmetic and evaluated in f64.
    let w = Waveform::sine(20.0, 1.234, 30.0);
    let g = Generator::new(&w, TICK_HZ);
    for n in [N - 1, N, N + 1, N + 7919] {
        let phase = g.phase_at(n);
        let exact = (u128::from(g.increment()) * u128::from(n)
            + u128::from(helmsman_firmware::waveform::phase_of_turns(30.0 / 360.0)))
            % (1u128 << 64);
        assert_eq!(u128::from(phase), exact, "phase at {n}");
        let turns = exact as f64 / 2f64.powi(64);
        let want = 20.0 * (std::f64::consts::TAU * turns).sin();
        let got = f64::from(g.value(n));
        assert!((got - want).abs() < 1e-4, "tick {n}: {got} vs {want}");
    }
    // The realised frequency differs from the asked one by less than one
    // increment step, so after 10^9 ticks the phase is off by < 1e-9 turn.
    let f_real = g.increment() as f64 / 2f64.powi(64) * f64::from(TICK_HZ);
    let drift_turns = (f_real - 1.234f32 as f64).abs() * N as f64 / f64::from(TICK_HZ);
    assert!(drift_turns < 1e-9, "{drift_turns}");

    // Square at 2 Hz: edges every 2500 ticks, exactly, around tick 10^9.
    let sq = Generator::new(&Waveform::square(10.0, 2.0, 0.0), TICK_HZ);
    let mut edges = Vec::new();
    for n in N..N + 10_000 {
        if sq.value(n) != sq.value(n - 1) {
            edges.push(n - N);
        }
    }
    assert_eq!(edges, [0, 2500, 5000, 7500]);

    // The sequencer jumped through 10^9 ticks of a repeated segment (one
    // play boundary per call) is where it would be had it ticked every tick.
    let program = [Segment {
        duration_us: 100_000_000,
        repeat: 2000,
        axes: [w, Waveform::ZERO, Waveform::ZERO],
    }];
    let mut seq = Sequencer::new(TICK_HZ);
    seq.arm(Some(0));
    let play = 1_000_000u64;
    for k in 0..=N / play {
        seq.step(k * play, &program);
    }
    match seq.step(N + 1234, &program) {
        Step::Playing { index, target_mt } => {
            assert_eq!(index, 0);
            assert_eq!(target_mt[0], g.value(1234));
        }
        other => panic!("{other:?}"),
    }
    // And it finishes on the tick it should: 2000 plays of 10^6 ticks.
    for k in (N / play + 1)..=2000 {
        seq.step(k * play - 1, &program);
        seq.step(k * play, &program);
    }
    assert_eq!(seq.step(2000 * play, &program), Step::Finished);
}

#[test]
fn a_million_seconds_of_the_coil_plant_do_not_drift() {
    // The plant's exact discretisation holds each voltage over a step; a
    // square wave of ±supply, 100 s half-periods, 10 s steps, 10^6 s.
    let rig = Rig::default();
    for mut plant in rig.plants() {
        let i_max = plant.v_supply() / plant.r_ohm();
        let (dt, half) = (10.0, 10usize);
        let mut at_cycle_end = Vec::new();
        for cycle in 0..(1_000_000.0 / (2.0 * half as f64 * dt)) as usize {
            for k in 0..2 * half {
                let v = if k < half { 1e3 } else { -1e3 }; // clamped to ±supply
                plant.step(v, dt);
                let i = plant.current();
                assert!(i.is_finite() && i.abs() <= i_max * (1.0 + 1e-12), "{i}");
            }
            if cycle % 1000 == 0 {
                at_cycle_end.push(plant.current());
            }
        }
        // 100 s is thousands of time constants: every cycle ends at −V/R,
        // exactly as the first did; nothing accumulates.
        for &i in &at_cycle_end {
            assert!((i + i_max).abs() <= 1e-12 * i_max, "{i} vs {}", -i_max);
        }
        let b = rig.field_t([plant.current(); 3], [0.0; 3], FieldModel::Exact);
        assert!(b.iter().all(|v| v.is_finite()));
    }
    // Against the analytic solution at the control tick, 10^6 steps of a
    // sub-time-constant square wave: the error stays at rounding level.
    let mut plant = rig.plants()[1];
    let (r, l, v) = (plant.r_ohm(), plant.l_h(), plant.v_supply());
    let dt = 1e-4;
    let a = (-dt * r / l).exp();
    let mut exact = 0.0f64;
    for k in 0..1_000_000u64 {
        let u = if (k / 200) % 2 == 0 { v } else { -v };
        plant.step(u, dt);
        exact = u / r + (exact - u / r) * a;
    }
    assert!((plant.current() - exact).abs() <= 1e-9 * v / r);
}

#[test]
fn adaptive_stepping_at_every_field_limit_and_tolerance_extreme_stays_finite() {
    use helmsman_sim::robot::world::adaptive::{Pair, Stepper, Tolerance};
    let rig = Rig::default();
    let per_amp = |p: [f64; 3]| rig.per_amp(p, FieldModel::Exact);
    for (pair, tol) in [Pair::Ros23, Pair::Ros34pw2]
        .into_iter()
        .flat_map(|p| [(p, 1e-10), (p, 1e-4), (p, 0.5)])
    {
        for state in ["0", "1"] {
            for mt in limit_combinations() {
                let on = rig.currents_for_mt(mt);
                // Switched on at 10 ms: a step in the field.
                let currents = |t: f64| if t < 0.01 { [0.0; 3] } else { on };
                let mut world = World::from_scene(&crawl_scene(state)).unwrap();
                let t = Tolerance {
                    pair,
                    tol,
                    ..Tolerance::default()
                };
                let what = format!("{} tol {tol}, {mt:?} from [{state}]", pair.name());
                Stepper::default()
                    .advance(&mut world, 0.05, &currents, &per_amp, &t)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                assert_sane(&world, &what);
            }
        }
    }
}

#[test]
fn adaptive_stepping_over_an_hour_of_crawling_stays_bounded() {
    use helmsman_sim::robot::world::adaptive::Pair;
    let rig = Rig::default();
    let per_amp = |p: [f64; 3]| rig.per_amp(p, FieldModel::Uniform);
    // By and Bz at 10 mT, 2 Hz, in antiphase: the crawl gait, for an hour.
    let amps = rig.currents_for_mt([0.0, 10.0, 10.0]);
    let currents = |t: f64| {
        let s = if (2.0 * t).fract() < 0.5 { 1.0 } else { -1.0 };
        [0.0, s * amps[1], -s * amps[2]]
    };
    for pair in [Pair::Ros23, Pair::Ros34pw2] {
        an_hour_of_crawling(pair, &currents, &per_amp);
    }
}

fn an_hour_of_crawling(
    pair: helmsman_sim::robot::world::adaptive::Pair,
    currents: &dyn Fn(f64) -> [f64; 3],
    per_amp: &dyn Fn([f64; 3]) -> [[f64; 3]; 3],
) {
    use helmsman_sim::robot::world::adaptive::{Stepper, Tolerance};
    let mut world = World::from_scene(&crawl_scene("0")).unwrap();
    let mut stepper = Stepper::default();
    let tol = Tolerance {
        pair,
        tol: 1e-3,
        ..Tolerance::default()
    };
    for minute in 1..=60 {
        stepper
            .advance(
                &mut world,
                60.0 * f64::from(minute),
                currents,
                per_amp,
                &tol,
            )
            .unwrap_or_else(|e| panic!("{}, minute {minute}: {e}", pair.name()));
        assert_sane(&world, &format!("{}, minute {minute}", pair.name()));
    }
    // It went somewhere, at a bounded speed (the gait's own stride bounds
    // it: two strides of at most the unit's full extension per period).
    let m = &world.modules[0];
    let travelled = (m.pose.x - 0.02).hypot(m.pose.y - 0.01);
    let bound = 3600.0 * 2.0 * 2.0 * 2.0 * m.unit.params.lx_m;
    assert!(
        travelled > 0.0 && travelled < bound,
        "{}: {travelled} m",
        pair.name()
    );
}

/// The stent's scene with the robot already in the channel.
fn stent_scene(dt_s: f64, method: &str) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/stent.toml");
    let mut scene = Scene::from_file(std::path::Path::new(path)).unwrap();
    scene.robot[0].position_mm = [0.0, 30.0];
    scene.dt_s = dt_s;
    if method == "rk4" {
        scene.integrator = Integrator::Rk4;
    }
    scene
}

#[test]
fn the_plastic_wall_keeps_the_same_width_from_tiny_to_the_largest_steps() {
    // +24 mT on the robot in the channel, then the field off: the wall's
    // plastic set follows the widest span the steps pass, so it does not
    // depend on whether a step lands on 45 degrees.
    let mut kept = Vec::new();
    for (method, dt) in [
        ("rk4", 1e-6),
        ("rk4", 1e-5),
        ("sdirk2", 1e-5),
        ("sdirk2", 5e-4),
        ("sdirk2", 5e-3),
        ("sdirk2", 0.99 * integrate::SDIRK2_DEFAULT_MAX_DT),
    ] {
        let what = format!("{method} at {dt:e} s");
        let mut world = World::from_scene(&stent_scene(dt, method)).unwrap();
        for b in [[0.0, 0.024, 0.0], [0.0; 3], [0.0, -0.024, 0.0], [0.0; 3]] {
            world
                .step(0.1, &|_| b)
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_sane(&world, &what);
        }
        assert_eq!(world.modules[0].phase().digit(), 0, "{what}");
        let width = world.sample().wall_width_m.unwrap();
        assert!(
            width.is_finite() && (width - 37e-3).abs() < 1e-3,
            "{what}: {width}"
        );
        kept.push(width);
    }
    let spread =
        kept.iter().fold(f64::MIN, |a, &b| a.max(b)) - kept.iter().fold(f64::MAX, |a, &b| a.min(b));
    assert!(spread < 1e-9, "{kept:?}");
    // The yield force's extremes: a wall that yields at once keeps the
    // widest span, a wall that never yields keeps nothing.
    for (yield_mn, want) in [(1e-9, 37.095e-3), (f64::INFINITY, 31e-3)] {
        let mut scene = stent_scene(5e-4, "sdirk2");
        scene.wall.yield_force_mn = yield_mn;
        let mut world = World::from_scene(&scene).unwrap();
        world.step(0.1, &|_| [0.0, 0.024, 0.0]).unwrap();
        world.step(0.1, &|_| [0.0; 3]).unwrap();
        let width = world.sample().wall_width_m.unwrap();
        assert!((width - want).abs() < 1e-5, "yield {yield_mn} mN: {width}");
    }
}

#[test]
fn the_rolling_cylinder_goes_as_far_from_tiny_to_large_steps() {
    // The snap and the roll to a stop: the cylinder's stick-slip on the
    // ground and its rolling resistance at each integrator's extremes.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/push.toml");
    let mut rolled = Vec::new();
    for (method, dt) in [
        ("rk4", 5e-6),
        ("rk4", 2.5e-5),
        ("sdirk2", 2.5e-5),
        ("sdirk2", 1e-4),
    ] {
        let what = format!("{method} at {dt:e} s");
        let mut scene = Scene::from_file(std::path::Path::new(path)).unwrap();
        scene.dt_s = dt;
        if method == "sdirk2" {
            scene.integrator = METHODS[1];
        }
        let mut world = World::from_scene(&scene).unwrap();
        let c0 = world.sample().cylinder_m.unwrap()[1];
        for (b, t) in [([0.0, 0.024, 0.0], 0.6), ([0.0; 3], 3.0)] {
            for _ in 0..(t / 0.01) as usize {
                world
                    .step(0.01, &|_| b)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
            }
            assert_sane(&world, &what);
        }
        let d = world.sample().cylinder_m.unwrap()[1] - c0;
        assert!(d.is_finite() && d > 0.0, "{what}: {d}");
        rolled.push(d);
    }
    let (lo, hi) = rolled
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &d| (a.min(d), b.max(d)));
    assert!(hi - lo < 0.05 * hi, "{rolled:?}");
}

#[test]
fn the_swimming_yaw_stays_finite_from_tiny_to_large_steps_under_every_limit() {
    // The open unit floating, its yaw inertial with the water's quadratic
    // drag: every field at its limits switched on at once, at the smallest
    // and the largest steps RK4 takes here, without the paddles' added
    // mass, with the scene's and with ten times it.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/swim.toml");
    for (dt, added) in [1e-6, 1e-4, 1.5e-4]
        .into_iter()
        .flat_map(|dt| [0.0, 1.0, 10.0].map(|k| (dt, k)))
    {
        for mt in limit_combinations() {
            let mut scene = Scene::from_file(std::path::Path::new(path)).unwrap();
            scene.dt_s = dt;
            scene.water.paddle_added_mass_coefficient *= added;
            scene.robot[0].state = helmsman_sim::scene::StableState::Open;
            scene.robot[0].position_mm = [30.0, 0.0];
            let mut world = World::from_scene(&scene).unwrap();
            let what = format!("dt {dt:e}, added mass x{added}, {mt:?}");
            let b = mt.map(|v| v * 1e-3);
            world
                .step(0.02, &|_| b)
                .unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_sane(&world, &what);
            let m = &world.modules[0];
            // From rest under a torque the quadratic drag bounds the rate by
            // its terminal value sqrt(tau / k): with the open unit's moment
            // (4 m, 0.35 A m2) in the largest field (40 mT) and the edges'
            // k = rho C t (hx^4 + hy^4) / 4 of the sheet at its opening. An
            // unstable step would overshoot it.
            let w = world.water.unwrap();
            let k = w.yaw_drag_coefficient(&m.sheet());
            let tau = 4.0 * m.unit.params.m_a_per_m * m.unit.params.v_m3 * 0.04;
            assert!(
                m.yaw_rate.abs() <= 1.01 * (tau / k).sqrt(),
                "{what}: yaw rate {}",
                m.yaw_rate
            );
        }
    }
}
