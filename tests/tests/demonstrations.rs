//! The crawl, the L path, the swim, the push and the stent end to end: each
//! example gait script runs with `helmsman run` against `hil-sim serve`
//! over a pseudo-terminal; the recorded telemetry must equal `helmsman
//! preview` of the same script (the firmware core computes both), and the
//! simulated robot must do what the study observed, or, where the model
//! misses, what docs/robot-model.md §8 says it does instead. Switching,
//! rotation and logic have their own files (`demo_*.rs`).

mod common;
mod demo_common;

use demo_common::Outcome;

#[test]
fn crawl_through_the_rig_by_its_quarter_period_gait() {
    let r = Outcome::served("crawl");
    // 4 s phase 0, 4 s phase pi, 2 s By alone, 2 s Bz alone, then 4 s with
    // Bz a quarter period early and 4 s with it a quarter period late, at
    // 2 Hz. Net motion is measured over whole periods, one period after each
    // change (the unit swings by its extension within a period).
    let per_period = |a: f64, b: f64| r.delta("m0_y_mm", a, b) / ((b - a) * 2.0);
    let in_phase = per_period(1.0, 4.0);
    let antiphase = per_period(5.0, 8.0);
    let y_alone = per_period(8.5, 10.0);
    let z_alone = per_period(10.5, 12.0);
    let forward = per_period(13.0, 16.0);
    let back = per_period(17.0, 20.0);
    // At most one extension per period: the rows cannot step further than
    // the unit opens. The quarter-period gait gets most of it.
    let extension = r
        .trajectory
        .f64s("m0_ext_mm")
        .iter()
        .fold(0.0f64, |a, &b| a.max(b));
    assert!(
        forward > 0.5 * extension && forward < extension,
        "Bz early crawls toward +Y by most of the extension {extension} mm: {forward} mm/period"
    );
    assert!(
        (forward + back).abs() < 0.1 * forward,
        "Bz late crawls as far toward -Y: {forward} and {back} mm/period"
    );
    assert!(
        (forward - 3.36).abs() < 0.1,
        "the documented 3.36 mm/period: {forward}"
    );
    for (what, d) in [("By alone", y_alone), ("Bz alone", z_alone)] {
        assert!(
            d.abs() < 0.05 * forward,
            "{what} moved {d} mm/period (crawl {forward})"
        );
    }
    // Documented miss (docs/robot-model.md §8): the study's in-phase and
    // antiphase gaits retrace their field path through the slew-limited
    // coils and move the model's robot by a few per cent of the crawl. If
    // this starts failing, the model has changed: update the test and the
    // docs.
    for (what, d) in [("phase 0", in_phase), ("phase pi", antiphase)] {
        assert!(
            d.abs() < 0.1 * forward,
            "documented miss: {what} moved {d} mm/period (crawl {forward})"
        );
    }
    assert!(
        in_phase < 0.0 && antiphase > 0.0,
        "documented miss: the in-phase gait goes the wrong way (-Y), the antiphase one +Y: \
         {in_phase} and {antiphase} mm/period"
    );
    // Crawling along body Y does not turn it.
    assert!(r.delta("m0_psi_deg", 0.0, 20.0).abs() < 1.0);
    eprintln!(
        "crawl: {forward:.3} mm per period with Bz a quarter period early, \
         {in_phase:.3} in phase, extension {extension:.2} mm"
    );
}

#[test]
fn l_path_goes_down_turns_clockwise_and_goes_left() {
    let r = Outcome::served("l-path");
    // Crawl down (0-2.5 s), rest (to 2.75 s), +By switch (to 3.75 s), +Bx
    // turn (to 5.25 s), -Bx switch back (to 6.25 s), rest (to 6.5 s), crawl
    // left with Bx+Bz (to 9 s).
    let (x, y) = (r.trajectory.f64s("m0_x_mm"), r.trajectory.f64s("m0_y_mm"));
    let at = |t: f64| {
        let i = r.at(t);
        (x[i], y[i])
    };
    let (start, corner_in, corner_out, end) = (at(0.0), at(2.7), at(6.45), at(9.4));
    let down = corner_in.1 - start.1;
    let across = corner_in.0 - start.0;
    assert!(
        down < -10.0,
        "first leg goes down (-y) 10 mm or more: {down} mm"
    );
    assert!(
        across.abs() < 0.1 * down.abs(),
        "first leg is straight: {across} mm across {down} mm"
    );
    assert_eq!(r.value("m0_state", 3.7), 1.0, "+By 24 mT switches to [1]");
    let turn = r.delta("m0_psi_deg", 2.7, 6.45);
    assert!(
        (turn + 90.0).abs() < 5.0,
        "turn is 90 +- 5 deg clockwise: {turn}"
    );
    assert_eq!(
        r.value("m0_state", 6.2),
        0.0,
        "-Bx 24 mT switches back to [0]"
    );
    let left = end.0 - corner_out.0;
    let drift = end.1 - corner_out.1;
    assert!(
        left < -10.0,
        "second leg goes left (-x) 10 mm or more: {left} mm"
    );
    assert!(
        drift.abs() < 0.1 * left.abs(),
        "second leg is straight: {drift} mm across {left} mm"
    );
    // The snaps at the corner move the centre by much less than a leg: the
    // body keeps its momentum while the rows fly apart (docs/robot-model.md
    // §6, the body's inertia).
    // The figures docs/robot-model.md §8 gives for this script.
    for (what, leg) in [("down", down), ("left", left)] {
        assert!(
            (leg + 16.5).abs() < 0.5,
            "the {what} leg is the documented 16.5 mm: {leg} mm"
        );
    }
    assert!(
        (turn + 87.0).abs() < 0.5,
        "the turn is the documented -87.0 deg: {turn}"
    );
    let corner = (corner_out.0 - corner_in.0).hypot(corner_out.1 - corner_in.1);
    assert!(
        corner < 0.1 * left.abs().min(down.abs()),
        "the corner moves the robot {corner} mm"
    );
    // The whole path stays in the 120 x 80 mm workspace.
    for (xi, yi) in x.iter().zip(&y) {
        assert!(xi.abs() <= 60.0 && yi.abs() <= 40.0, "({xi}, {yi}) mm");
    }
    eprintln!(
        "l-path: down {down:.1} mm, turn {turn:.1} deg, left {left:.1} mm, corner {corner:.2} mm"
    );
}

#[test]
fn swimming_starts_with_a_crawl_into_the_water() {
    let r = Outcome::served("swim");
    // Crawl into the water (0-6 s, body Y along global +x; the water starts
    // 30 mm ahead, at x = 0), +Bz (6-7 s), +Bx 24 mT (7-7.5 s), swim phase 0
    // (7.5-7.9 s), phase pi (7.9-8.3 s).
    assert_eq!(r.value("m0_water", 0.0), 0.0, "starts on land");
    let toward = r.delta("m0_x_mm", 0.0, 6.0);
    assert!(
        toward > 30.0,
        "the crawl takes it 30 mm and more, into the water: {toward} mm"
    );
    assert_eq!(
        r.value("m0_water", 6.0),
        1.0,
        "in the water after the crawl"
    );
    // Documented miss (docs/robot-model.md, swimming): Bz puts no torque on
    // the tilt angle in this model, so +Bz (6-7 s) does not switch the
    // unit. If this starts failing, the model has changed: update the test
    // and the docs.
    assert_eq!(
        r.value("m0_state", 6.9),
        0.0,
        "documented miss: +Bz does not switch"
    );
    // The script then switches it as the model can (+Bx 24 mT along body
    // Y, 7-7.5 s) and swims: phase 0 (7.5-7.9 s) toward +y, phase pi
    // (7.9-8.3 s) toward -y, in the water throughout.
    assert_eq!(r.value("m0_state", 7.45), 1.0, "+Bx 24 mT switches");
    let (up, down) = (r.delta("m0_y_mm", 7.5, 7.9), r.delta("m0_y_mm", 7.9, 8.3));
    assert!(up > 20.0, "phase 0 swims toward +y: {up} mm");
    assert!(down < -20.0, "phase pi swims toward -y: {down} mm");
    for t in [7.5, 7.9, 8.3] {
        assert_eq!(r.value("m0_water", t), 1.0, "in the water at {t} s");
    }
    // The study: 25 mm in 135 ms (185 mm/s), at a stroke frequency it does
    // not give. Documented miss (docs/robot-model.md, swimming): under way
    // (each swim's second period of 0.2 s, the first starting from rest or
    // from the other stroke) the script's 5 Hz swims about half as fast,
    // with the paddles' drag and added mass on the open unit's geometry
    // (nothing fitted). The test asserts what the model does: slower than
    // the factor 1.5, faster than a third.
    let measured = 25.0 / 0.135;
    let under_way = [
        r.delta("m0_y_mm", 7.7, 7.9) / 0.2,
        -r.delta("m0_y_mm", 8.1, 8.3) / 0.2,
    ];
    for speed in under_way {
        assert!(
            speed > measured / 3.0 && speed < measured / 1.5,
            "documented miss: swims at {speed} mm/s under way (study {measured} mm/s)"
        );
        assert!(
            (speed - 90.5).abs() < 3.0,
            "the documented 90 and 91 mm/s under way: {speed} mm/s"
        );
    }
    assert!(
        (toward - 39.9).abs() < 1.0,
        "the documented 39.9 mm crawl into the water: {toward} mm"
    );
    // The robot, coasting after the last stroke, stays in the workspace.
    let (x, y) = (r.trajectory.f64s("m0_x_mm"), r.trajectory.f64s("m0_y_mm"));
    for (xi, yi) in x.iter().zip(&y) {
        assert!(xi.abs() <= 60.0 && yi.abs() <= 40.0, "({xi}, {yi}) mm");
    }
    eprintln!(
        "swim: crawled {toward:.2} mm into the water in 6 s; swims {up:.1} mm then {down:.1} mm in 0.4 s each, {:.0} and {:.0} mm/s under way",
        under_way[0], under_way[1]
    );
}

#[test]
fn the_snap_pushes_the_cylinder() {
    let r = Outcome::served("push");
    let end = *r.trajectory.f64s("t_s").last().unwrap() - r.start_s;
    assert_eq!(r.value("m0_state", 1.9), 1.0, "+By snaps the unit open");
    let pushed = r.delta("cyl_y_mm", 0.0, end);
    // The study's cylinder ends 18 mm out (docs/robot-model.md, energy
    // release: the rolling resistance is fitted to it; the robot's recoil
    // is predicted).
    assert!(
        (pushed - 18.0).abs() < 0.3 * 18.0,
        "the snap rolls the cylinder 18 mm +- 30 %: {pushed} mm"
    );
    assert!(
        r.delta("cyl_y_mm", end - 1.0, end).abs() < 0.01,
        "the cylinder has come to rest"
    );
    // The robot recoils by about half its extension and stays in the
    // 120 x 80 mm workspace.
    let (x, y) = (r.trajectory.f64s("m0_x_mm"), r.trajectory.f64s("m0_y_mm"));
    for (xi, yi) in x.iter().zip(&y) {
        assert!(
            xi.abs() <= 60.0 && yi.abs() <= 40.0,
            "robot at ({xi}, {yi}) mm"
        );
    }
    let recoil = r.delta("m0_y_mm", 0.0, end);
    assert!(recoil < 0.0, "the robot recoils: {recoil} mm");
    // The figures docs/robot-model.md §8 gives: the fitted 18.1 mm and the
    // predicted 14.2 mm recoil.
    assert!(
        (pushed - 18.12).abs() < 0.3,
        "the documented 18.1 mm: {pushed} mm"
    );
    assert!(
        (recoil + 14.16).abs() < 0.5,
        "the documented 14.2 mm recoil: {recoil} mm"
    );
    eprintln!("push: cylinder moved {pushed:.2} mm (study: 18 mm), robot {recoil:.2} mm");
}

#[test]
fn the_stent_crawls_into_the_channel_deploys_and_crawls_out() {
    let r = Outcome::served("stent");
    // Crawl in (0-4 s), rest (to 4.25 s), deploy (to 5.75 s), hold (to
    // 7.25 s), retract (to 8.75 s), rest (to 9 s), crawl out (to 13 s).
    let rest = r.value("wall_mm", 0.0);
    assert!(
        (rest - 31.0).abs() < 0.01,
        "the channel starts at 31 mm: {rest}"
    );
    let start = r.value("m0_y_mm", 0.0);
    let inside = r.value("m0_y_mm", 4.2);
    // The channel's walls begin 5 mm ahead (wall.y_mm in the scene).
    assert!(
        inside > 5.0 + 12.5,
        "crawls well into the channel (+y): at {inside} mm"
    );
    assert_eq!(r.value("m0_state", 4.2), 0.0, "crawls in in State [0]");
    assert_eq!(r.value("m0_state", 5.7), 1.0, "+By 24 mT deploys it");
    let widest = r
        .trajectory
        .f64s("wall_mm")
        .iter()
        .fold(f64::MIN, |a, &b| a.max(b));
    assert!(
        (widest - 37.0).abs() < 1.0,
        "the snap widens the wall to 37 +- 1 mm: {widest} mm"
    );
    assert_eq!(r.value("m0_state", 8.7), 0.0, "-By 24 mT retracts it");
    let end = r.value("m0_y_mm", 13.0);
    assert!(
        (end - start).abs() < 5.0,
        "the retracted robot crawls out to within 5 mm of its start: {end} mm from {start}"
    );
    // The wall deforms plastically (docs/robot-model.md, stent): it keeps
    // the width with the field off, after switching back, and after the
    // robot has left.
    for t in [7.2, 8.7, 13.0] {
        let held = r.value("wall_mm", t);
        assert!(
            (held - 37.0).abs() < 1.0,
            "the wall stays at 37 +- 1 mm: {held} mm at {t} s"
        );
        assert!(
            (held - widest).abs() < 0.2,
            "the wall keeps the width the snap pressed it to, {widest} mm: {held} mm at {t} s"
        );
    }
    let held = r.value("wall_mm", 7.2);
    eprintln!("stent: {inside:.1} mm in, wall {widest:.2} mm at the snap, held {held:.1} mm, out to {end:.2} mm");
}
