//! The study's demonstrations, end to end: each example gait script runs
//! with `helmsman run` against `hil-sim serve` over a pseudo-terminal; the
//! recorded telemetry must equal `helmsman preview` of the same script (the
//! firmware core computes both), and the simulated robot must do what the
//! study observed. The expected behaviour of each scene is physics.md §3.

mod common;

use common::{helmsman, out_dir, repo, text, Csv, Sim};

/// Control ticks per second of the simulated device (from its `Info`).
const TICK_HZ: f64 = 10_000.0;

/// One demonstration run over the serial path, with what it left behind.
struct Run {
    telemetry: Csv,
    trajectory: Csv,
    /// Simulated time at which the program started (its tick 0), s.
    start_s: f64,
}

impl Run {
    /// Runs `examples/NAME.toml` against `hil-sim serve --scene NAME`.
    fn of(name: &str) -> Run {
        let dir = out_dir(&format!("demo-{name}"));
        let out = dir.to_string_lossy().to_string();
        let sim = Sim::serve(&["--scene", name, "--out", &out]);
        let script = repo().join(format!("examples/{name}.toml"));
        let telemetry = dir.join("telemetry.csv");
        let o = helmsman(&[
            "run",
            &script.to_string_lossy(),
            "--port",
            &sim.port,
            "--record",
            &telemetry.to_string_lossy(),
        ]);
        assert!(o.status.success(), "helmsman run {name}: {}", text(&o));
        sim.finish();
        let telemetry = Csv::read(&telemetry);
        let (t, tick) = (telemetry.f64s("t_s"), telemetry.f64s("tick"));
        let start_s = tick[0] / TICK_HZ - t[0];
        let run = Run {
            telemetry,
            trajectory: Csv::read(&dir.join("trajectory.csv")),
            start_s,
        };
        run.telemetry_matches_preview(name);
        run
    }

    /// Every telemetry sample while the program runs equals the preview's
    /// setpoint at the same tick, to the last printed digit.
    fn telemetry_matches_preview(&self, name: &str) {
        let script = repo().join(format!("examples/{name}.toml"));
        let o = helmsman(&["preview", &script.to_string_lossy(), "--csv"]);
        assert!(o.status.success(), "preview {name}: {}", text(&o));
        let preview = Csv::parse(&String::from_utf8_lossy(&o.stdout));
        let state = self.telemetry.col("state");
        let t = self.telemetry.f64s("t_s");
        let mut compared = 0;
        for (i, row) in self.telemetry.rows.iter().enumerate() {
            if row[state] != "Running" {
                continue;
            }
            let k = (t[i] * TICK_HZ).round() as usize;
            let Some(p) = preview.rows.get(k) else {
                continue;
            };
            for axis in ["bx_mt", "by_mt", "bz_mt"] {
                let got: f64 = row[self.telemetry.col(axis)].parse().unwrap();
                let want: f64 = p[preview.col(axis)].parse().unwrap();
                assert_eq!(
                    got, want,
                    "{name}: {axis} at program tick {k}: telemetry {got}, preview {want}"
                );
            }
            compared += 1;
        }
        assert!(
            compared * 2 > self.telemetry.rows.len(),
            "{name}: only {compared} of {} telemetry rows were compared",
            self.telemetry.rows.len()
        );
    }

    /// The trajectory row nearest program time `t` (s).
    fn at(&self, t: f64) -> usize {
        let ts = self.trajectory.f64s("t_s");
        let want = t + self.start_s;
        (0..ts.len())
            .min_by(|&a, &b| (ts[a] - want).abs().total_cmp(&(ts[b] - want).abs()))
            .expect("trajectory has rows")
    }

    /// A column's value at program time `t`.
    fn value(&self, column: &str, t: f64) -> f64 {
        self.trajectory.f64s(column)[self.at(t)]
    }

    /// Change of a column between program times `a` and `b`.
    fn delta(&self, column: &str, a: f64, b: f64) -> f64 {
        self.value(column, b) - self.value(column, a)
    }
}

#[test]
fn crawl_direction_flips_with_phase_and_one_axis_goes_nowhere() {
    let r = Run::of("crawl");
    // 4 s phase 0, 4 s phase pi, 2 s By alone, 2 s Bz alone, at 2 Hz. Net
    // motion is measured over whole periods, one period after each change
    // (the unit swings by its extension within a period).
    let per_period = |a: f64, b: f64| r.delta("m0_y_mm", a, b) / ((b - a) * 2.0);
    let forward = per_period(1.0, 4.0);
    let back = per_period(5.0, 8.0);
    let y_alone = per_period(8.5, 10.0);
    let z_alone = per_period(10.5, 12.0);
    assert!(
        forward > 0.05,
        "phase 0 crawls toward +Y: {forward} mm/period"
    );
    assert!(back < -0.05, "phase pi crawls toward -Y: {back} mm/period");
    assert!(
        (forward + back).abs() < 0.1 * forward,
        "the two phases are mirror images: {forward} and {back}"
    );
    for (what, d) in [("By alone", y_alone), ("Bz alone", z_alone)] {
        assert!(
            d.abs() < 0.02 * forward,
            "{what} moved {d} mm/period (forward {forward})"
        );
    }
    // Crawling along body Y does not turn it.
    assert!(r.delta("m0_psi_deg", 0.0, 12.0).abs() < 1.0);
    eprintln!("crawl: {forward:.3} mm per period through the coils");
}

#[test]
fn l_path_goes_down_turns_clockwise_and_goes_left() {
    let r = Run::of("l-path");
    // Crawl (phase pi, 0-4 s), +By switch (4-5 s), +Bx turn (5-6.5 s),
    // -Bx switch back (6.5-7.5 s), crawl with Bx+Bz (7.5-11.5 s).
    let down = r.delta("m0_y_mm", 0.0, 4.0);
    assert!(down < -0.5, "first leg goes down (-y): {down} mm");
    assert!(r.delta("m0_x_mm", 0.0, 4.0).abs() < 0.1 * down.abs());
    assert_eq!(r.value("m0_state", 4.9), 1.0, "+By 24 mT switches to [1]");
    let turn = r.delta("m0_psi_deg", 4.0, 6.4);
    assert!(
        (turn + 90.0).abs() < 10.0,
        "turn is 90 deg clockwise: {turn}"
    );
    assert_eq!(
        r.value("m0_state", 7.4),
        0.0,
        "-Bx 24 mT switches back to [0]"
    );
    let left = r.delta("m0_x_mm", 7.5, 11.5);
    assert!(left < -0.5, "second leg goes left (-x): {left} mm");
    assert!(r.delta("m0_y_mm", 7.5, 11.5).abs() < 0.1 * left.abs());
}

#[test]
fn swimming_starts_with_a_crawl_toward_the_water() {
    let r = Run::of("swim");
    // Crawl toward the water (0-4 s, body Y along global +x), +Bz (4-5 s),
    // swim phase 0 (5-8 s), phase pi (8-11 s).
    let toward = r.delta("m0_x_mm", 1.0, 4.0);
    assert!(
        toward > 0.0,
        "the crawl heads for the water (+x): {toward} mm"
    );
    // Documented misses (docs/robot-model.md, swimming): through the
    // slew-limited coils the crawl covers only this much in the script's
    // 4 s, so the robot never reaches the water 30 mm away, and Bz cannot
    // switch the unit in this model anyway. The swimming itself (direction
    // by phase) is checked at the model level in hil-sim/tests. If these
    // start failing, the model has changed: update the test and the docs.
    assert_eq!(
        r.value("m0_water", 10.9),
        0.0,
        "documented miss: never reaches the water"
    );
    assert_eq!(
        r.value("m0_state", 5.0),
        0.0,
        "documented miss: +Bz does not switch"
    );
    eprintln!("swim: crawled {toward:.2} mm toward the water in 3 s");
}

#[test]
fn the_snap_pushes_the_cylinder() {
    let r = Run::of("push");
    let end = *r.trajectory.f64s("t_s").last().unwrap() - r.start_s;
    assert_eq!(r.value("m0_state", 1.9), 1.0, "+By snaps the unit open");
    let pushed = r.delta("cyl_y_mm", 0.0, end);
    assert!(
        pushed > 0.1,
        "the snap pushes the cylinder forward: {pushed} mm"
    );
    // The study saw 18 mm; the free robot of the model recoils and gives the
    // cylinder far less (docs/robot-model.md, energy release).
    eprintln!("push: cylinder moved {pushed:.2} mm (study: 18 mm)");
}

#[test]
fn the_stent_crawls_toward_the_channel_deploys_and_retracts() {
    let r = Run::of("stent");
    // Crawl in (0-4 s), deploy (4-5.5 s), hold (5.5-7 s), retract (7-8.5 s),
    // crawl out (8.5-12.5 s).
    let rest = r.value("wall_mm", 0.0);
    assert!(
        (rest - 31.0).abs() < 0.01,
        "the channel starts at 31 mm: {rest}"
    );
    let toward = r.delta("m0_y_mm", 1.0, 4.0);
    assert!(
        toward > 0.0,
        "phase 0 crawls toward the channel (+y): {toward} mm"
    );
    assert_eq!(r.value("m0_state", 5.4), 1.0, "+By 24 mT deploys it");
    assert_eq!(r.value("m0_state", 8.4), 0.0, "-By 24 mT retracts it");
    let out = r.delta("m0_y_mm", 9.0, 12.5);
    assert!(out < 0.0, "the retracted robot crawls back (-y): {out} mm");
    // Documented miss (docs/robot-model.md, "Through the rig"): through the
    // slew-limited coils the crawl covers only a few mm in the script's 4 s,
    // so the robot has not entered the channel when it deploys, and the
    // wall is never touched. With ideal field steps (hil-sim/tests) it
    // enters and the snap widens the wall to 37 mm. If this starts failing,
    // the model has changed: update the test and the docs.
    let widest = r
        .trajectory
        .f64s("wall_mm")
        .iter()
        .fold(f64::MIN, |a, &b| a.max(b));
    assert!(
        widest < 31.01,
        "documented miss: the wall is not reached ({widest} mm)"
    );
    eprintln!("stent: crawled {toward:.2} mm toward the channel; wall stays at {widest:.1} mm");
}
