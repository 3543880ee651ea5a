//! The study's demonstrations (physics.md §3) reproduced at the world level:
//! the shipped scene files, driven by the study's field sequences written as
//! functions of time, with the uniform field the robot's position does not
//! change. Where the model does not reproduce an observation, the test says
//! so and asserts what the model does instead (docs/robot-model.md explains).
//!
//! Amplitudes the study does not state (the crawl and rotation gaits) are
//! named constants here; they are gait choices within the coil limits, not
//! model parameters.

use std::path::Path;

use helmsman_sim::robot::world::{StepError, World};
use helmsman_sim::scene::Scene;

/// Square-wave amplitude of the crawl gaits (mT): within the z limit of 15 mT.
const CRAWL_MT: f64 = 10.0;
/// Crawl frequency (Hz), as the study states.
const CRAWL_HZ: f64 = 2.0;
/// Switching field of the demonstrations (mT), as the study states.
const SWITCH_MT: f64 = 24.0;
/// Step the tests hand to the world (s); the world sub-steps at the scene's `dt_s`.
const DT: f64 = 1e-3;

fn scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.toml"));
    Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn world(name: &str) -> World {
    World::from_scene(&scene(name)).unwrap()
}

/// The protocol's square wave (50 % duty): `+amp` for the first half of
/// each period from `phase_deg`, `-amp` for the second.
fn square(t: f64, amp: f64, f: f64, phase_deg: f64) -> f64 {
    if (f * t + phase_deg / 360.0).rem_euclid(1.0) < 0.5 {
        amp
    } else {
        -amp
    }
}

/// A linear ramp from 0 to `to` over `duration`, then held.
fn ramp(t: f64, to: f64, duration: f64) -> f64 {
    to * (t / duration).min(1.0)
}

/// Runs `world` for `duration` s under the uniform field `f(t)` (mT, global,
/// `t` from the start of this call), calling `watch` after every step.
fn run_watch(
    world: &mut World,
    duration: f64,
    f: impl Fn(f64) -> [f64; 3],
    watch: impl FnMut(&World),
) {
    run_mapped(world, duration, f, &|b, _| b, watch);
}

/// As [`run_watch`], with `map(centre field T, position m)` giving the field
/// at a position from the field the rig is asked for at its centre.
fn run_mapped(
    world: &mut World,
    duration: f64,
    f: impl Fn(f64) -> [f64; 3],
    map: &dyn Fn([f64; 3], [f64; 3]) -> [f64; 3],
    mut watch: impl FnMut(&World),
) {
    let t0 = world.time;
    let n = (duration / DT).round() as usize;
    for k in 0..n {
        let b = f(k as f64 * DT).map(|v| v * 1e-3);
        world.step(DT, &|p| map(b, p)).unwrap();
        watch(world);
    }
    assert!((world.time - t0 - duration).abs() < 1e-6);
}

fn run(world: &mut World, duration: f64, f: impl Fn(f64) -> [f64; 3]) {
    run_watch(world, duration, f, |_| {});
}

fn state(world: &World, i: usize) -> u8 {
    world.sample().modules[i].state
}

/// Body-Y displacement of module 0 over `duration` s of a By + Bz crawl gait.
fn crawl_by_bz(by: f64, bz: f64, phase_deg: f64, duration: f64) -> f64 {
    let mut w = world("crawl");
    run(&mut w, duration, |t| {
        [
            0.0,
            square(t, by, CRAWL_HZ, 0.0),
            square(t, bz, CRAWL_HZ, phase_deg),
        ]
    });
    let m = &w.sample().modules[0];
    assert!(
        m.x_m.abs() < 1e-9,
        "no drift across the crawl axis: {}",
        m.x_m
    );
    m.y_m
}

#[test]
fn demo1_switching_ys_by_ramps_and_holding_at_zero() {
    let mut w = world("switching");
    assert_eq!(state(&w, 0), 0);
    // +By 0 -> 30 mT over 0.75 s switches [0] -> [1].
    run(&mut w, 1.0, |t| [0.0, ramp(t, 30.0, 0.75), 0.0]);
    assert_eq!(state(&w, 0), 1);
    // It stays in [1] at zero field.
    run(&mut w, 1.0, |_| [0.0; 3]);
    assert_eq!(state(&w, 0), 1);
    // 0 -> -30 mT switches it back.
    run(&mut w, 1.0, |t| [0.0, ramp(t, -30.0, 0.75), 0.0]);
    assert_eq!(state(&w, 0), 0);
    run(&mut w, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&w, 0), 0);
    let snaps = &w.modules[0].snaps;
    assert_eq!(snaps.len(), 2, "{snaps:?}");
    // The forward snap happens during the ramp, below the ramp's 30 mT.
    assert!(snaps[0].0 < 0.75, "{snaps:?}");
    // The XS unit beside it is not switched by By.
    assert_eq!(w.modules[1].snaps.len(), 0, "{:?}", w.modules[1].snaps);
    // A robot under By alone does not move or turn.
    let m = &w.sample().modules[0];
    assert!(
        (m.x_m - 0.015).hypot(m.y_m) < 1e-12 && m.psi_rad.abs() < 1e-9,
        "{m:?}"
    );
}

#[test]
fn demo1_xs_switches_under_bx_and_not_under_by() {
    // Module 1 of the scene is the XS unit; module 0 (YS) ignores Bx.
    let mut w = world("switching");
    run(&mut w, 1.0, |t| [0.0, ramp(t, 30.0, 0.75), 0.0]);
    assert_eq!(state(&w, 1), 0, "By is along the XS magnetisation");
    // Close the YS unit again (the Bx ramps below would turn it open), and
    // let the field off in 0.25 s as a rig's slew limit does. Nothing holds
    // a heading in this scene, and a closed YS unit under Bx is at an
    // unstable one: turned by ψ it feels Bx sin ψ along body Y, opens a
    // little, and its net moment turns it further. A step from −30 mT to
    // zero seeds that: it releases the closed stop's spring, and the closed
    // unit (underdamped about State [0], ζ ≈ 0.35) rings open by half a
    // degree just as Bx begins.
    run(&mut w, 1.0, |t| {
        let release = ((1.0 - t) / 0.25).min(1.0);
        [0.0, ramp(t, -30.0, 0.75) * release, 0.0]
    });
    assert_eq!((state(&w, 0), state(&w, 1)), (0, 0));
    run(&mut w, 1.0, |t| [ramp(t, 30.0, 0.75), 0.0, 0.0]);
    assert_eq!((state(&w, 0), state(&w, 1)), (0, 1));
    run(&mut w, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&w, 1), 1);
    run(&mut w, 1.0, |t| [ramp(t, -30.0, 0.75), 0.0, 0.0]);
    assert_eq!((state(&w, 0), state(&w, 1)), (0, 0));
}

#[test]
fn demo1_rotation_fields_do_not_switch() {
    // The 10 mT fields used to rotate the robot leave State [0] alone.
    for b in [[0.0, 10.0, 0.0], [0.0, -10.0, 0.0], [10.0, 0.0, 0.0]] {
        let mut w = world("switching");
        run(&mut w, 0.5, |_| b);
        assert_eq!(state(&w, 0), 0, "{b:?}");
    }
}

#[test]
fn demo2_crawl_direction_flips_with_phase() {
    let forward = crawl_by_bz(CRAWL_MT, CRAWL_MT, 0.0, 4.0);
    let backward = crawl_by_bz(CRAWL_MT, CRAWL_MT, 180.0, 4.0);
    // Phase 0 toward +Y, phase pi toward -Y. Under ideal steps the unit
    // opens and closes in milliseconds, faster than friction can move the
    // body (at most mu g), so the rows fly apart about a centre that keeps
    // its momentum and most of each stroke is lost: a few tenths of a mm
    // per period (docs/robot-model.md §6).
    assert!(forward > 0.5e-3, "phase 0: {forward}");
    assert!(backward < -0.5e-3, "phase pi: {backward}");
    // The model's mirror symmetry makes the two equal and opposite.
    assert!(
        (forward + backward).abs() < 1e-3 * forward,
        "{forward} {backward}"
    );
}

#[test]
fn demo2_single_axis_drive_goes_nowhere() {
    let reference = crawl_by_bz(CRAWL_MT, CRAWL_MT, 0.0, 4.0);
    let by_only = crawl_by_bz(CRAWL_MT, 0.0, 0.0, 4.0);
    let bz_only = crawl_by_bz(0.0, CRAWL_MT, 0.0, 4.0);
    assert!(by_only.abs() < 1e-3 * reference, "By alone: {by_only}");
    assert!(bz_only.abs() < 1e-3 * reference, "Bz alone: {bz_only}");
}

#[test]
fn demo3_full_turn_in_state_1() {
    let mut w = world("rotate");
    // The robot starts closed; a +By ramp opens it first (its net moment
    // then points along body +Y, global +y).
    assert_eq!(state(&w, 0), 0);
    run(&mut w, 1.0, |t| [0.0, ramp(t, SWITCH_MT, 0.6), 0.0]);
    run(&mut w, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&w, 0), 1);
    assert!(w.sample().modules[0].psi_rad.abs() < 1e-9);
    let mut psi = Vec::new();
    // The study's sequence, and +By to close the turn (10 mT each).
    for b in [
        [-10.0, 0.0, 0.0],
        [0.0, -10.0, 0.0],
        [10.0, 0.0, 0.0],
        [0.0, 10.0, 0.0],
    ] {
        run(&mut w, 1.0, |_| b);
        psi.push(w.sample().modules[0].psi_rad.to_degrees());
        assert_eq!(state(&w, 0), 1, "stays open while turning");
    }
    // Counter-clockwise quarter turns, continuously: 90, 180, 270, 360.
    for (k, p) in psi.iter().enumerate() {
        let want = 90.0 * (k + 1) as f64;
        assert!((p - want).abs() < 2.0, "{psi:?}");
    }
    // Rigid rotation: the centre stays put.
    let m = &w.sample().modules[0];
    assert!(m.x_m.hypot(m.y_m) < 1e-4);
}

/// The open robot turns toward a field until its torque no longer beats
/// the rows' Coulomb hold: it stops where `|m_net| B sin δ = μ W r`, with
/// `r` the distance of the facets' centres from the centre (each contact
/// slides along its own circle), `½ √(Lx² + (Lx + Δ)²)` for the open rows
/// `Lx + Δ` apart: 0.75° at 10 mT.
#[test]
fn demo3_the_turn_stops_where_the_torque_meets_the_facets_coulomb_hold() {
    let s = scene("rotate");
    let mu = s.friction.mu;
    let mut w = World::from_scene(&s).unwrap();
    run(&mut w, 1.0, |t| [0.0, ramp(t, SWITCH_MT, 0.6), 0.0]);
    run(&mut w, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&w, 0), 1);
    // The field a quarter turn ahead (the moment points along global +y).
    run(&mut w, 3.0, |_| [-10.0, 0.0, 0.0]);
    let m = &w.modules[0];
    let mn = m.unit.net_moment(m.tilt.theta_a);
    let moment = mn[0].hypot(mn[1]);
    let lx = m.unit.params.lx_m;
    let lever = 0.5 * lx.hypot(lx + 2.0 * lx * m.tilt.theta_a.sin());
    let want = (mu * m.weight() * lever / (moment * 10e-3))
        .asin()
        .to_degrees();
    let heading = w.sample().modules[0].psi_rad.to_degrees();
    let short = 90.0 - heading;
    assert!(
        (short - want).abs() < 0.02 * want,
        "stops {short}° short of the field, the hold gives {want}°"
    );
}

#[test]
fn demo3_no_rotation_in_state_0() {
    // State [0] has no net moment: the same fields do not turn it.
    let mut w = world("crawl");
    run(&mut w, 1.0, |_| [-10.0, 0.0, 0.0]);
    assert!(w.sample().modules[0].psi_rad.abs() < 1e-9);
}

/// The device's default slew limit (mT/s): the edges the robot sees
/// through the rig, without the coils' lag.
const SLEW_MT_PER_S: f64 = 500.0;

/// As [`run_mapped`], with each axis of the field moving from `last` (mT,
/// updated) toward `f(t)` by at most [`SLEW_MT_PER_S`]: the field as the
/// device's limiter shapes it.
fn run_slewed(
    world: &mut World,
    duration: f64,
    f: &dyn Fn(f64) -> [f64; 3],
    last: &mut [f64; 3],
    map: &dyn Fn([f64; 3], [f64; 3]) -> [f64; 3],
) {
    let n = (duration / DT).round() as usize;
    let max = SLEW_MT_PER_S * DT;
    for k in 0..n {
        let target = f(k as f64 * DT);
        for (b, t) in last.iter_mut().zip(target) {
            *b += (t - *b).clamp(-max, max);
        }
        let b = last.map(|v| v * 1e-3);
        world.step(DT, &|p| map(b, p)).unwrap();
    }
}

/// The L path under a field map (see [`run_mapped`]), with the edges of
/// the device's slew limit. The legs use the quarter-period gait (Bz a
/// quarter period late: toward body -Y), the gait that crawls through a
/// slew-limited rig (docs/robot-model.md §8), and the coils rest at zero
/// before each switch so that no Bz tips the unit while it snaps.
fn l_path(map: &dyn Fn([f64; 3], [f64; 3]) -> [f64; 3]) {
    let mut w = world("l-path");
    let mut last = [0.0; 3];
    let mut run =
        |w: &mut World, d: f64, f: &dyn Fn(f64) -> [f64; 3]| run_slewed(w, d, f, &mut last, map);
    let start = w.sample().modules[0].clone();
    // Crawl down: By + Bz, Bz a quarter period late.
    run(&mut w, 2.5, &|t| {
        [
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            square(t, CRAWL_MT, CRAWL_HZ, -90.0),
        ]
    });
    run(&mut w, 0.25, &|_| [0.0; 3]);
    let corner = w.sample().modules[0].clone();
    assert!(corner.y_m < start.y_m - 10e-3, "down: {corner:?}");
    assert!((corner.x_m - start.x_m).abs() < 1e-6);
    // Switch to [1] at the corner, turn with +Bx, switch back with -Bx.
    run(&mut w, 0.5, &|_| [0.0, SWITCH_MT, 0.0]);
    assert_eq!(state(&w, 0), 1);
    run(&mut w, 1.0, &|_| [10.0, 0.0, 0.0]);
    let turned = w.sample().modules[0].clone();
    assert!(
        (turned.psi_rad.to_degrees() + 90.0).abs() < 2.0,
        "90 degrees clockwise: {}",
        turned.psi_rad.to_degrees()
    );
    // Body Y now lies along global +x.
    let body_y = w.modules[0].pose.to_global([0.0, 1.0, 0.0]);
    assert!((body_y[0] - 1.0).abs() < 1e-3, "{body_y:?}");
    run(&mut w, 0.5, &|_| [-SWITCH_MT, 0.0, 0.0]);
    assert_eq!(state(&w, 0), 0);
    run(&mut w, 0.25, &|_| [0.0; 3]);
    // The snaps moved the centre by much less than a leg: the body keeps
    // its momentum while the rows fly apart.
    let before = w.sample().modules[0].clone();
    let shift = (before.x_m - corner.x_m).hypot(before.y_m - corner.y_m);
    assert!(shift < 0.5e-3, "the corner moved the robot {shift} m");
    // Crawl left with Bx + Bz: the same gait in the body frame.
    run(&mut w, 2.5, &|t| {
        [
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, -90.0),
        ]
    });
    let end = w.sample().modules[0].clone();
    assert!(end.x_m < before.x_m - 10e-3, "left: {end:?}");
    // The second leg is as long as the first (same gait and duration) and
    // nearly perpendicular to it.
    let leg1 = start.y_m - corner.y_m;
    let leg2 = before.x_m - end.x_m;
    assert!((leg1 - leg2).abs() < 0.05 * leg1, "{leg1} {leg2}");
    assert!((end.y_m - before.y_m).abs() < 0.05 * leg2);
}

#[test]
fn a_snap_on_the_ground_leaves_the_centre_where_it_was() {
    // A snap under +By with a Bz of -0.1 µT (what the z coil still carries a
    // quarter second after a crawl), which makes the front row a hair
    // heavier than the rear. The massless sheet balances friction at every
    // instant, so the heavier row holds and the other takes the extension:
    // the centre jumps by nearly half of it (the heavier row still slips a
    // few slip velocities, as the loads differ by a few parts in 10⁴ with
    // the rows as far apart as the opening puts them). With the body's
    // inertia the rows fly apart about a centre that keeps its momentum.
    let shift = |inertia: bool| {
        let mut s = scene("l-path");
        s.friction.inertia = inertia;
        let mut w = World::from_scene(&s).unwrap();
        let y0 = w.sample().modules[0].y_m;
        run(&mut w, 0.5, |t| [0.0, ramp(t, SWITCH_MT, 0.05), -1e-4]);
        assert_eq!(state(&w, 0), 1);
        let m = &w.sample().modules[0];
        (m.y_m - y0, m.extension_m)
    };
    let (massless, extension) = shift(false);
    let (inertial, _) = shift(true);
    assert!(
        massless.abs() > 0.35 * extension && massless.abs() < 0.52 * extension,
        "massless: {massless} m, half the extension {}",
        0.5 * extension
    );
    assert!(
        inertial.abs() < 1e-3 * extension,
        "with inertia: {inertial} m against an extension of {extension} m"
    );
}

#[test]
fn demo4_l_path() {
    l_path(&|b, _| b);
}

#[test]
fn demo4_l_path_under_the_exact_map_of_the_default_rig() {
    // The scene asks for the exact map: the robot crosses the workspace away
    // from the centre, where the default rig's field differs from its centre
    // value. The coil currents are those that give the centre field.
    use helmsman_sim::coil::{FieldModel, Rig};
    let rig = Rig::default();
    l_path(&|b, p| {
        let currents = rig.currents_for_mt(b.map(|v| v * 1e3));
        rig.field_t(currents, p, FieldModel::Exact)
    });
}

#[test]
fn demo5_swimming_direction_by_phase_and_speed() {
    // Crawl from land into the water with Bx + Bz (body Y along global x),
    // Bz a quarter period early, through the device's slew limit.
    let mut w = world("swim");
    assert!(!w.sample().modules[0].in_water);
    let mut last = [0.0; 3];
    let crawl = |t| {
        [
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, 90.0),
        ]
    };
    run_slewed(&mut w, 7.0, &crawl, &mut last, &|b, _| b);
    run_slewed(&mut w, 0.25, &|_| [0.0; 3], &mut last, &|b, _| b);
    // The closed unit rests on the bottom and keeps crawling in the water.
    let entered = w.sample().modules[0].clone();
    assert!(entered.in_water && entered.x_m > 10e-3, "{entered:?}");
    // The study switches with a positive Bz in the water. Bz puts no
    // in-plane torque on the disks in this model, so it cannot switch the
    // unit (docs/robot-model.md "Swimming"): the test records that...
    run(&mut w, 0.5, |_| [0.0, 0.0, 15.0]);
    assert_eq!(state(&w, 0), 0, "Bz does not switch the modelled unit");
    // ...and switches with the in-plane field along body Y instead.
    run(&mut w, 0.5, |_| [SWITCH_MT, 0.0, 0.0]);
    assert_eq!(state(&w, 0), 1);
    // Two periods toward +y, then two toward −y, as the example script
    // does (the scene starts the robot 22 mm below the pool's middle, so
    // both stay in the water), at the script's 5 Hz and at 10 Hz.
    let base = w.clone();
    let swim = |hz: f64| {
        let mut w = base.clone();
        let period = 1.0 / hz;
        let mut swim = |phase: f64| {
            let y = |w: &World| w.sample().modules[0].y_m;
            let y0 = y(&w);
            let stroke = |t| [3.0, square(t, 3.0, hz, 0.0), square(t, 5.0, hz, phase)];
            run(&mut w, period, stroke);
            let y1 = y(&w);
            // The second period, in step with the first.
            run(&mut w, period, |t| stroke(t + period));
            assert_eq!(state(&w, 0), 1);
            assert!(w.sample().modules[0].in_water, "still in the water");
            // Whole run, and the second period's (under way) speed (m/s).
            (y(&w) - y0, (y(&w) - y1) / period)
        };
        let (forward, forward_speed) = swim(0.0);
        let (backward, backward_speed) = swim(180.0);
        eprintln!(
            "swim at {hz} Hz: {forward} m then {backward} m in {} s each; under way {forward_speed} and {backward_speed} m/s",
            2.0 * period
        );
        assert!(forward > 10e-3, "phase 0 toward +y at {hz} Hz: {forward}");
        assert!(
            backward < -10e-3,
            "phase pi toward -y at {hz} Hz: {backward}"
        );
        [forward_speed, -backward_speed]
    };
    // Measured: 25 mm in 135 ms (185 mm/s); the study gives no stroke
    // frequency. With the paddles' drag and added mass on the open unit's
    // geometry (nothing fitted), the script's 5 Hz swims about half as
    // fast: a documented miss (docs/robot-model.md "Swimming"), asserted
    // as what the model does (slower than the factor 1.5, faster than a
    // third). At 10 Hz the same model is within the factor 1.5.
    let measured = 25e-3 / 0.135;
    for speed in swim(SWIM_HZ) {
        assert!(
            speed > measured / 3.0 && speed < measured / 1.5,
            "documented miss at {SWIM_HZ} Hz: model {speed} m/s vs {measured} m/s"
        );
    }
    for speed in swim(10.0) {
        assert!(
            speed > measured / 1.5 && speed < 1.5 * measured,
            "at 10 Hz: model {speed} m/s vs {measured} m/s"
        );
    }
}

/// Square-wave frequency of the swimming gait (Hz). The study does not state
/// it; 5 Hz is within the coils' bandwidth.
const SWIM_HZ: f64 = 5.0;

#[test]
fn demo6_snap_pushes_the_cylinder() {
    let push = |backstop: bool, slip_mm_s: f64| {
        let mut s = scene("push");
        s.cylinder.backstop = backstop;
        s.friction.slip_velocity_mm_s = slip_mm_s;
        let mut w = World::from_scene(&s).unwrap();
        let c0 = w.sample().cylinder_m.unwrap()[1];
        let r0 = w.sample().modules[0].y_m;
        run(&mut w, 0.6, |_| [0.0, SWITCH_MT, 0.0]);
        assert_eq!(state(&w, 0), 1);
        // One snap, located inside the step where it happened.
        let snaps = &w.modules[0].snaps;
        assert_eq!(snaps.len(), 1, "{snaps:?}");
        assert!(snaps[0].0 > 0.0 && snaps[0].0 < 0.6);
        // The field off while the cylinder rolls to a stop.
        run(&mut w, 4.0, |_| [0.0; 3]);
        let s = w.sample();
        (s.cylinder_m.unwrap()[1] - c0, s.modules[0].y_m - r0)
    };
    // A free robot: the snap rolls the cylinder forward; the light robot
    // recoils, mostly by half its extension (its rear row slides back while
    // the front row pushes), and stays in the workspace.
    let (cyl, robot) = push(false, 1.0);
    assert!(cyl > 1e-3, "cylinder pushed: {cyl}");
    assert!(robot < 0.0 && robot > -40e-3, "robot recoils: {robot}");
    // Braced against a stop, the robot gives the cylinder more of the energy.
    let (braced, _) = push(true, 1.0);
    assert!(braced > cyl, "{braced} vs {cyl}");
    // The friction law's regularisation is not what sets the result.
    let (finer, _) = push(false, 0.5);
    assert!((finer - cyl).abs() < 0.2 * cyl, "{finer} vs {cyl}");
    // A cylinder that only slides (no rolling: a huge rolling resistance)
    // goes a fraction of the distance: rolling is what carries it.
    let mut s = scene("push");
    s.cylinder.rolling_resistance = s.cylinder.mu;
    let mut w = World::from_scene(&s).unwrap();
    let c0 = w.sample().cylinder_m.unwrap()[1];
    run(&mut w, 0.6, |_| [0.0, SWITCH_MT, 0.0]);
    run(&mut w, 4.0, |_| [0.0; 3]);
    let sliding = w.sample().cylinder_m.unwrap()[1] - c0;
    assert!(sliding < 0.3 * cyl, "sliding {sliding} vs rolling {cyl}");
    // The study saw 18 mm; the rolling resistance is fitted to it on the
    // full path (docs/robot-model.md "Push").
    eprintln!(
        "push: free {cyl} m (robot {robot} m), braced {braced} m, sliding only {sliding} m; observed 0.018 m"
    );
}

#[test]
fn demo7_stent_widens_the_wall_while_snapping_and_lets_the_robot_leave() {
    let mut w = world("stent");
    let y_in = scene("stent").wall.y_mm[0] * 1e-3;
    // Crawl into the channel, Bz a quarter period early, through the
    // device's slew limit.
    let mut last = [0.0; 3];
    let crawl = |t| {
        [
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            square(t, CRAWL_MT, CRAWL_HZ, 90.0),
        ]
    };
    run_slewed(&mut w, 3.0, &crawl, &mut last, &|b, _| b);
    run_slewed(&mut w, 0.25, &|_| [0.0; 3], &mut last, &|b, _| b);
    let inside = w.sample();
    assert!(inside.modules[0].y_m > y_in + 5e-3, "{inside:?}");
    assert_eq!(inside.wall_width_m, Some(31e-3));
    // Switch with By = 24 mT: the wall widens.
    let mut peak: f64 = 0.0;
    run_watch(
        &mut w,
        0.5,
        |_| [0.0, SWITCH_MT, 0.0],
        |w| peak = peak.max(w.sample().wall_width_m.unwrap()),
    );
    assert_eq!(state(&w, 0), 1);
    // The side beams bulge most at 45 degrees, on the way to State [1]:
    // 25 mm + 2 * 14.6 mm * (sqrt 2 - 1) = 37.1 mm, the study's 37 mm.
    assert!(peak > 36e-3, "peak width {peak}");
    eprintln!("stent: peak wall width {peak} m during the snap");
    // At the model's State [1] (about 82 degrees) the bulge is only about
    // 1.9 mm a side, so the open 25 mm unit no longer reaches the wall; the
    // wall keeps its widening less its elastic spring-back F_y / k
    // (docs/robot-model.md "Stent").
    // The widest span is at 45 degrees, whether or not a step lands there.
    let wall = w.wall.unwrap();
    let lx = w.modules[0].unit.params.lx_m;
    let widest = wall.robot_span(lx * (2f64.sqrt() - 1.0));
    let kept = widest - wall.yield_force / wall.stiffness;
    run(&mut w, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&w, 0), 1);
    let held = w.sample().wall_width_m.unwrap();
    assert!((held - kept).abs() < 1e-9, "held {held} m, kept {kept} m");
    assert!((held - 37e-3).abs() < 1e-3, "held {held} m");
    // An elastic wall (no yield) does not keep it: the same run relaxes
    // to the rest width.
    let mut s = scene("stent");
    s.wall.yield_force_mn = f64::INFINITY;
    let mut elastic = World::from_scene(&s).unwrap();
    let mut last = [0.0; 3];
    run_slewed(&mut elastic, 3.0, &crawl, &mut last, &|b, _| b);
    run_slewed(&mut elastic, 0.25, &|_| [0.0; 3], &mut last, &|b, _| b);
    run(&mut elastic, 0.5, |_| [0.0, SWITCH_MT, 0.0]);
    run(&mut elastic, 0.5, |_| [0.0; 3]);
    assert_eq!(state(&elastic, 0), 1);
    assert_eq!(elastic.sample().wall_width_m, Some(31e-3));
    // By = -24 mT switches back and the robot crawls out, Bz a quarter
    // period late.
    run(&mut w, 0.5, |_| [0.0, -SWITCH_MT, 0.0]);
    assert_eq!(state(&w, 0), 0);
    let y_back = w.sample().modules[0].y_m;
    let mut last = [0.0, -SWITCH_MT, 0.0];
    run_slewed(&mut w, 0.25, &|_| [0.0; 3], &mut last, &|b, _| b);
    let crawl = |t| {
        [
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            square(t, CRAWL_MT, CRAWL_HZ, -90.0),
        ]
    };
    run_slewed(&mut w, 3.0, &crawl, &mut last, &|b, _| b);
    let out = w.sample().modules[0].y_m;
    assert!(
        out < y_back - 15e-3 && out < y_in,
        "left the channel: {out}"
    );
}

#[test]
fn demo7_a_wall_that_the_open_unit_reaches_holds_it_in_place() {
    // With a closed robot as wide as the channel, the open unit presses on
    // the wall and the wall's friction anchors it: the crawl gait no longer
    // moves it. This is the mechanism a stent relies on, shown with the
    // robot's width as the one changed parameter.
    let mut s = scene("stent");
    s.wall.robot_width_mm = s.wall.rest_width_mm;
    // An elastic wall, so that it keeps pressing.
    s.wall.yield_force_mn = f64::INFINITY;
    s.robot[0].state = helmsman_sim::scene::StableState::Open;
    s.robot[0].position_mm = [0.0, 30.0];
    let mut w = World::from_scene(&s).unwrap();
    let held = w.sample();
    assert!(held.wall_width_m.unwrap() > 31e-3 + 2e-3, "{held:?}");
    let y0 = held.modules[0].y_m;
    run(&mut w, 2.0, |t| {
        [
            0.0,
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
            square(t, CRAWL_MT, CRAWL_HZ, 0.0),
        ]
    });
    assert_eq!(state(&w, 0), 1);
    assert!((w.sample().modules[0].y_m - y0).abs() < 1e-4);
}

#[test]
fn demo8_two_module_logic() {
    let mut w = world("logic");
    // Global state [ij]: i the right (YS) module, j the left (XS) module.
    let digits = |w: &World| (state(w, 0), state(w, 1));
    assert_eq!(digits(&w), (0, 0));
    let steps = [
        ([0.0, SWITCH_MT, 0.0], (1, 0)),
        ([30.0, 0.0, 0.0], (1, 1)),
        ([0.0, -SWITCH_MT, 0.0], (0, 1)),
        ([-30.0, 0.0, 0.0], (0, 0)),
    ];
    for (b, want) in steps {
        run(&mut w, 0.5, |_| b);
        run(&mut w, 0.5, |_| [0.0; 3]);
        assert_eq!(digits(&w), want, "after {b:?}");
    }
}

#[test]
fn extremes_stay_finite_and_large_steps_are_refused() {
    let mut w = world("crawl");
    assert!(matches!(
        w.step(2.0, &|_| [0.0; 3]),
        Err(StepError::StepTooLarge { .. })
    ));
    assert!(matches!(
        w.step(f64::NAN, &|_| [0.0; 3]),
        Err(StepError::InvalidStep(_))
    ));
    assert!(matches!(
        w.step(1e-3, &|_| [f64::NAN, 0.0, 0.0]),
        Err(StepError::NonFiniteField { .. })
    ));
    // Fields at the limits, from both end stops, with the longest step.
    for theta in [0.0, std::f64::consts::FRAC_PI_2] {
        for sign in [1.0, -1.0] {
            let mut w = world("crawl");
            w.modules[0].tilt.theta_a = theta;
            let b = [30e-3 * sign, 25e-3 * sign, 15e-3 * sign];
            w.step(1.0, &|_| b).unwrap();
            let m = &w.sample().modules[0];
            assert!(m.theta_a_rad.is_finite() && m.x_m.is_finite() && m.psi_rad.is_finite());
            assert!((-0.01..=std::f64::consts::FRAC_PI_2 + 0.01).contains(&m.theta_a_rad));
        }
    }
    // The explicit integrator refuses a step beyond its stability limit
    // instead of returning garbage.
    let mut s = scene("switching");
    s.integrator = helmsman_sim::integrate::Integrator::Rk4;
    s.dt_s = 0.05;
    let mut w = World::from_scene(&s).unwrap();
    assert!(matches!(
        w.step(0.05, &|_| [0.0, 0.02, 0.0]),
        Err(StepError::Integrator { .. })
    ));
}

#[test]
fn the_field_is_asked_for_at_each_module() {
    let mut w = world("logic");
    let at = w.field_at();
    assert_eq!(at, vec![[0.015, 0.0, 0.0], [-0.015, 0.0, 0.0]]);
    // A field that exists only on the right switches only the right module.
    let b = |p: [f64; 3]| {
        if p[0] > 0.0 {
            [0.0, 0.024, 0.0]
        } else {
            [0.0; 3]
        }
    };
    for _ in 0..500 {
        w.step(DT, &b).unwrap();
    }
    assert_eq!((state(&w, 0), state(&w, 1)), (1, 0));
}

#[test]
fn quasi_static_fidelity_switches_at_the_quasi_static_threshold() {
    let mut s = scene("switching");
    s.fidelity = helmsman_sim::scene::Fidelity::QuasiStatic;
    s.adaptive = None;
    let mut w = World::from_scene(&s).unwrap();
    let th = w.modules[0].unit.switching_fields([0.0, 1.0]).unwrap();
    // Just below the forward threshold nothing happens; just above, it snaps.
    let below = th.forward_t * 0.98;
    w.step(0.1, &|_| [0.0, below, 0.0]).unwrap();
    assert_eq!(state(&w, 0), 0);
    w.step(0.1, &|_| [0.0, th.forward_t * 1.02, 0.0]).unwrap();
    assert_eq!(state(&w, 0), 1);
    w.step(0.1, &|_| [0.0; 3]).unwrap();
    assert_eq!(state(&w, 0), 1);
    w.step(0.1, &|_| [0.0, -th.back_t * 0.98, 0.0]).unwrap();
    assert_eq!(state(&w, 0), 1);
    w.step(0.1, &|_| [0.0, -th.back_t * 1.02, 0.0]).unwrap();
    assert_eq!(state(&w, 0), 0);
}
