//! The crawl on other rigs: the quarter-period gait of `examples/crawl.toml`
//! through the full simulated path (firmware core with its slew limit and
//! current loop, R-L coils, robot) on coils of half and twice the default
//! inductance, and on a device whose y and z slew limits are 20 % apart.
//! A user's rig is never the default one: the crawl's direction must hold
//! and its advance stay a large part of the unit's extension. How much of
//! the extension it gets depends on how fast the unit opens, since friction
//! can accelerate the body by at most mu g (docs/robot-model.md §8 gives the
//! spread, against a target of 25 %). A robot whose disks fit its mass
//! crawls by the study's own in-phase gait through the same rigs
//! (docs/robot-parameters.md).

use helmsman_firmware::Config;
use helmsman_host::gait::Program;
use helmsman_sim::coil::Rig;
use helmsman_sim::robot::world::Sample;
use helmsman_sim::scenes;
use helmsman_sim::sim::{device_config, Simulator};

/// Control ticks per second of the simulated device.
const TICK_HZ: f64 = 10_000.0;

/// `examples/crawl.toml`, compiled as the host compiles it.
fn crawl_script() -> Program {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/crawl.toml");
    helmsman_host::gait::parse_file(&script).unwrap()
}

/// Where the quarter-period blocks (Bz early, then late) start in program
/// time (s), from the script's own labels and durations.
fn quarter_blocks(program: &Program) -> (f64, f64) {
    let start_of = |prefix: &str| -> f64 {
        let i = program
            .sources
            .iter()
            .position(|s| s.label.as_deref().is_some_and(|l| l.starts_with(prefix)))
            .unwrap_or_else(|| panic!("no segment labelled {prefix:?}"));
        program.segments[..i]
            .iter()
            .map(|s| f64::from(s.duration_us) * 1e-6 * f64::from(s.repeat))
            .sum()
    };
    (
        start_of("crawl +Y (Bz a quarter period early)"),
        start_of("crawl -Y (Bz a quarter period late)"),
    )
}

/// Advance per period (mm, body Y = global y at heading 0) of the crawl
/// script's two quarter-period blocks on `rig` driven by `config`.
fn quarter_crawl(rig: Rig, config: Config) -> Result<(f64, f64), String> {
    let scene = scenes::load("crawl").unwrap();
    let program = crawl_script();
    let (forward_at, back_at) = quarter_blocks(&program);
    let mut sim = Simulator::with_rig(&scene, rig, config).unwrap();
    sim.start_program(&program.segments).unwrap();
    let t0 = sim.tick() as f64 / TICK_HZ;
    assert!(sim.run_until_idle(((program.duration_s() + 5.0) * TICK_HZ) as u64));
    assert!(sim.world_error().is_none(), "{:?}", sim.world_error());
    if let Some(fault) = sim.device().fault() {
        return Err(format!("the device latched {:?}", fault.fault));
    }
    let samples: Vec<_> = sim
        .records()
        .iter()
        .filter_map(|r| r.world.clone())
        .collect();
    Ok(advances(&samples, t0, forward_at, back_at))
}

/// Advance per period (mm along global y) of the blocks starting at
/// program times `forward_at` and `back_at`, each over its last three of
/// four periods (the first lets the robot settle into the new gait), in
/// `samples` whose program starts at simulated time `t0`.
fn advances(samples: &[Sample], t0: f64, forward_at: f64, back_at: f64) -> (f64, f64) {
    let y_at = |t: f64| {
        let want = t0 + t;
        let s = samples
            .iter()
            .min_by(|a, b| (a.t_s - want).abs().total_cmp(&(b.t_s - want).abs()))
            .unwrap();
        s.modules[0].y_m * 1e3
    };
    let per_period = |a: f64| (y_at(a + 4.0) - y_at(a + 1.0)) / 6.0;
    (per_period(forward_at), per_period(back_at))
}

/// The default rig with every pair's inductance scaled by `k`, and the
/// device configured for it.
fn inductance_times(k: f64) -> (Rig, Config) {
    let mut axes = *Rig::default().axes();
    for pair in &mut axes {
        pair.l_h *= k;
    }
    let rig = Rig::new(axes).unwrap();
    let config = device_config(&rig);
    (rig, config)
}

/// The default rig, the device's y and z slew limits set to `y` and `z`
/// mT/s.
fn slews(y: f32, z: f32) -> (Rig, Config) {
    let rig = Rig::default();
    let mut config = device_config(&rig);
    config.slew_mt_per_s[1] = y;
    config.slew_mt_per_s[2] = z;
    (rig, config)
}

/// The rigs a user may have, by name: the default one, coils of half the
/// inductance, coils of twice the inductance with the slew limit lowered
/// to what they follow (70 %), and the y and z slew limits 20 % apart
/// either way.
fn user_rigs() -> Vec<(&'static str, (Rig, Config))> {
    let nominal = device_config(&Rig::default()).slew_mt_per_s[1];
    let (rig, mut slow) = inductance_times(2.0);
    slow.slew_mt_per_s = [0.7 * nominal; 3];
    vec![
        (
            "default rig",
            (Rig::default(), device_config(&Rig::default())),
        ),
        ("coils at half the inductance", inductance_times(0.5)),
        ("coils at twice the inductance, slew 70 %", (rig, slow)),
        (
            "z slewing 20 % slower than y",
            slews(nominal, 0.8 * nominal),
        ),
        (
            "y slewing 20 % slower than z",
            slews(0.8 * nominal, nominal),
        ),
    ]
}

/// The unit's extension (mm) at its opening under the crawl's 10 mT.
fn extension_mm() -> f64 {
    let scene = scenes::load("crawl").unwrap();
    let world = helmsman_sim::robot::world::World::from_scene(&scene).unwrap();
    let unit = &world.modules[0].unit;
    // Where the elastic torque balances the field's along body Y, between
    // the closed state and the zero-field barrier.
    let net = |t: f64| unit.denergy(t) - unit.magnetic_force(t, [0.0, 10e-3]);
    // The first crossing from opening (net < 0) to holding (net > 0).
    let step = 1e-3;
    let mut hi = step;
    while net(hi) < 0.0 {
        assert!(hi < unit.barrier().unwrap(), "10 mT would switch the unit");
        hi += step;
    }
    let mut lo = hi - step;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if net(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    unit.extension(lo) * 1e3
}

#[test]
fn the_crawl_holds_on_other_coils_and_slew_limits() {
    let rig = Rig::default();
    let config = device_config(&rig);
    let (forward, back) = quarter_crawl(rig, config).unwrap();
    let extension = extension_mm();
    // Coils of twice the inductance cannot follow the default slew on z
    // with the default supply: the device says so with a latched fault
    // rather than playing a field it does not make. Their user lowers the
    // slew limit to what the coils follow.
    let (rig, config) = inductance_times(2.0);
    let refused = quarter_crawl(rig, config);
    assert!(
        refused.as_ref().is_err_and(|e| e.contains("TrackingError")),
        "twice the inductance at the default slew: {refused:?}"
    );
    let variants = user_rigs();
    for (what, (rig, config)) in variants {
        let (f, b) = quarter_crawl(rig, config).unwrap_or_else(|e| panic!("{what}: {e}"));
        eprintln!(
            "{what}: {f:.3} / {b:.3} mm per period (default rig {forward:.3} / {back:.3}, \
             extension {extension:.3} mm)"
        );
        assert!(
            f > 0.5 * extension && f < extension,
            "{what}: toward +Y {f} mm/period, extension {extension} mm"
        );
        assert!(
            (f + b).abs() < 0.1 * f,
            "{what}: toward -Y {b} mm/period against {f} toward +Y"
        );
        // Against the default rig: within the target's 25 % where the unit
        // opens as fast, and the documented misses where it opens slower
        // (docs/robot-model.md §8: the anchored row holds longer), each at
        // the figure the docs give.
        let ratio = f / forward;
        let documented = match what {
            "coils at twice the inductance, slew 70 %" => Some(1.34),
            "y slewing 20 % slower than z" => Some(1.25),
            _ => None,
        };
        match documented {
            Some(r) => assert!(
                (ratio - r).abs() < 0.03,
                "{what}: {ratio:.3} of the default rig's advance, documented {r}"
            ),
            None => assert!(
                (ratio - 1.0).abs() < 0.25,
                "{what}: {ratio:.3} of the default rig's advance"
            ),
        }
    }
}

/// Advance per period (mm) of the quarter-period blocks under ideal field
/// steps ([`helmsman_sim::ideal`]): no slew limit, no coils.
fn ideal_quarter_crawl() -> (f64, f64) {
    let scene = scenes::load("crawl").unwrap();
    let program = crawl_script();
    let (forward_at, back_at) = quarter_blocks(&program);
    let samples = helmsman_sim::ideal::run(&scene, &program.segments, 0.0).unwrap();
    advances(&samples, 0.0, forward_at, back_at)
}

#[test]
fn ideal_steps_crawl_less_than_the_rig() {
    // Documented miss against the target "within 25 % of ideal steps"
    // (docs/robot-model.md §8): an ideal step opens the unit in about two
    // milliseconds, faster than friction can accelerate the 0.5 g body
    // (mu g), so the rows fly apart about a centre that keeps its momentum
    // and most of each stroke is lost. The rig's ramps give friction the
    // time to hold the anchored row. If this starts failing, the model has
    // changed: update the test and the docs.
    let (ideal_forward, ideal_back) = ideal_quarter_crawl();
    let rig = Rig::default();
    let config = device_config(&rig);
    let (forward, _) = quarter_crawl(rig, config).unwrap();
    eprintln!("ideal steps: {ideal_forward:.3} / {ideal_back:.3} mm per period; rig {forward:.3}");
    assert!(ideal_forward > 0.0 && ideal_back < 0.0);
    assert!(
        ideal_forward < 0.25 * forward,
        "ideal steps {ideal_forward} against the rig's {forward} mm/period"
    );
}

/// Advance per period (mm along global y) of the blocks of the crawl
/// script whose labels start with `labels`, over periods 2 to 4 of each,
/// through the simulator on `rig` driven by `config`.
fn blocks_through(
    scene: &helmsman_sim::scene::Scene,
    labels: &[&str],
    rig: Rig,
    config: Config,
) -> Vec<f64> {
    let program = crawl_script();
    let mut sim = Simulator::with_rig(scene, rig, config).unwrap();
    sim.start_program(&program.segments).unwrap();
    let t0 = sim.tick() as f64 / TICK_HZ;
    assert!(sim.run_until_idle(((program.duration_s() + 5.0) * TICK_HZ) as u64));
    assert!(sim.world_error().is_none(), "{:?}", sim.world_error());
    assert!(sim.device().fault().is_none(), "{:?}", sim.device().fault());
    let samples: Vec<_> = sim
        .records()
        .iter()
        .filter_map(|r| r.world.clone())
        .collect();
    let y_at = |t: f64| {
        let want = t0 + t;
        samples
            .iter()
            .min_by(|a, b| (a.t_s - want).abs().total_cmp(&(b.t_s - want).abs()))
            .unwrap()
            .modules[0]
            .y_m
            * 1e3
    };
    labels
        .iter()
        .map(|label| {
            let i = program
                .sources
                .iter()
                .position(|s| s.label.as_deref().is_some_and(|l| l.starts_with(label)))
                .unwrap_or_else(|| panic!("no segment labelled {label:?}"));
            let at: f64 = program.segments[..i]
                .iter()
                .map(|s| f64::from(s.duration_us) * 1e-6 * f64::from(s.repeat))
                .sum();
            (y_at(at + 2.0) - y_at(at + 0.5)) / 3.0
        })
        .collect()
}

/// docs/robot-parameters.md: a robot whose disks fit its 0.5 g (moment
/// 1/119 of the printed one, the modulus scaled alike so that every
/// switching field stays) does not crawl by the study's own gait, By and Bz
/// in phase, through the rigs a user may have either: the slewed field
/// retraces its path, and what the robot's lag leaves of a stroke is a few
/// per cent of the extension, its sign set by the rig. By alone and Bz
/// alone go nowhere, and antiphase mirrors in phase.
#[test]
fn a_robot_whose_disks_fit_its_mass_crawls_by_the_studys_gait_only_by_its_lag() {
    let mut scene = scenes::load("crawl").unwrap();
    let unit = &mut scene.robot[0].unit;
    unit.v_cm3 = Some(0.79 / 119.0);
    unit.e_mpa = Some(0.53 / 119.0);
    let labels = [
        "crawl +Y (phase 0)",
        "crawl -Y (phase pi)",
        "By alone",
        "Bz alone",
    ];
    let mut signs = Vec::new();
    let variants = user_rigs();
    for (what, (rig, config)) in variants {
        let [forward, back, by_alone, bz_alone] = blocks_through(&scene, &labels, rig, config)[..]
        else {
            unreachable!()
        };
        eprintln!(
            "{what}: in phase {forward:.3}, antiphase {back:.3}, By alone {by_alone:.4}, \
             Bz alone {bz_alone:.4} mm per period"
        );
        // Under 0.3 mm a period: 6 % of the 4.72 mm extension, and a sixth
        // of what this robot's quarter-period gait crawls on any of these
        // rigs (1.6 to 2.0 mm); the lightest robot crawled 0.24 to 0.41 mm
        // by this gait when its closed tilt inertia left out the rows.
        assert!(forward.abs() < 0.3, "{what}: in phase {forward} mm/period");
        // Mirrored within 10 %, or within what the scene's error-controlled
        // steps (tol 1e-6) resolve: 0.02 to 0.05 mm of position over the
        // run (docs/benchmarks/crawl.md), 0.01 mm a period over these three
        // periods; the lag this robot is left with is a few hundredths.
        assert!(
            (forward + back).abs() < (0.1 * forward.abs()).max(0.01),
            "{what}: antiphase {back} against in phase {forward}"
        );
        for (axis, alone) in [("By", by_alone), ("Bz", bz_alone)] {
            assert!(
                alone.abs() < 0.05 * forward.abs(),
                "{what}: {axis} alone {alone} mm/period against {forward}"
            );
        }
        signs.push(forward.signum());
    }
    // The rig decides the direction: it is not the gait's.
    assert!(
        signs.contains(&1.0) && signs.contains(&-1.0),
        "the in-phase gait went one way through every rig: {signs:?}"
    );
}
