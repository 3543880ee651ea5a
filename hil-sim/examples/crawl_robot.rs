//! The crawl of one robot through the whole path and under ideal steps.
//!
//! Runs `examples/crawl.toml` on a scene (the built-in `crawl` by default,
//! or the scene file given as the first argument) through the simulator
//! (firmware core, slew limit, current loop, R-L coils) on the default rig
//! and on rigs a user may have (coils of half and twice the inductance,
//! the y and z slew limits 20 % apart), and under ideal field steps, and
//! prints the advance per period of each of the script's gaits: the
//! study's (Bz in phase with By toward +Y, in antiphase toward -Y), By
//! alone, Bz alone, and the quarter-period gaits. The tables of
//! docs/robot-model.md §8 come from it.
//!
//! ```text
//! cargo run --release -p helmsman-sim --example crawl_robot [SCENE]
//! ```

use helmsman_firmware::Config;
use helmsman_gait::Program;
use helmsman_sim::coil::Rig;
use helmsman_sim::robot::world::Sample;
use helmsman_sim::scene::Scene;
use helmsman_sim::scenes;
use helmsman_sim::sim::{device_config, Simulator};

/// The script's blocks, by the label their segment starts with.
const GAITS: [(&str, &str); 6] = [
    ("in phase (+Y)", "crawl +Y (phase 0)"),
    ("antiphase (-Y)", "crawl -Y (phase pi)"),
    ("By alone", "By alone"),
    ("Bz alone", "Bz alone"),
    ("quarter early (+Y)", "crawl +Y (Bz a quarter"),
    ("quarter late (-Y)", "crawl -Y (Bz a quarter"),
];

/// Start (s, program time) of the first segment whose label starts with
/// `prefix`.
fn start_of(program: &Program, prefix: &str) -> anyhow::Result<f64> {
    let i = program
        .sources
        .iter()
        .position(|s| s.label.as_deref().is_some_and(|l| l.starts_with(prefix)))
        .ok_or_else(|| anyhow::anyhow!("no segment labelled {prefix:?}"))?;
    Ok(program.segments[..i]
        .iter()
        .map(|s| f64::from(s.duration_us) * 1e-6 * f64::from(s.repeat))
        .sum())
}

/// Advance per period (mm along global y) over periods 2 to 4 of each gait.
fn advances(program: &Program, samples: &[Sample], t0: f64) -> anyhow::Result<Vec<f64>> {
    let y_at = |t: f64| {
        let want = t0 + t;
        samples
            .iter()
            .min_by(|a, b| (a.t_s - want).abs().total_cmp(&(b.t_s - want).abs()))
            .map_or(f64::NAN, |s| s.modules[0].y_m * 1e3)
    };
    GAITS
        .iter()
        .map(|(_, label)| {
            let at = start_of(program, label)?;
            Ok((y_at(at + 2.0) - y_at(at + 0.5)) / 3.0)
        })
        .collect()
}

/// The script through the simulator on `rig` driven by `config`.
fn full_path(
    scene: &Scene,
    program: &Program,
    rig: Rig,
    config: Config,
) -> anyhow::Result<Vec<f64>> {
    let tick_hz = f64::from(scene.tick_hz);
    let mut sim = Simulator::with_rig(scene, rig, config)?;
    sim.start_program(&program.segments)?;
    let t0 = sim.tick() as f64 / tick_hz;
    sim.run_until_idle(((program.duration_s() + 5.0) * tick_hz) as u64);
    if let Some(e) = sim.world_error() {
        anyhow::bail!("the world failed: {e}");
    }
    if let Some(fault) = sim.device().fault() {
        anyhow::bail!("the device latched {:?}", fault.fault);
    }
    let samples: Vec<_> = sim
        .records()
        .iter()
        .filter_map(|r| r.world.clone())
        .collect();
    advances(program, &samples, t0)
}

fn main() -> anyhow::Result<()> {
    let scene = scenes::load(&std::env::args().nth(1).unwrap_or("crawl".into()))?;
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/crawl.toml");
    let program = helmsman_gait::parse_file(&script)?;
    let nominal = device_config(&Rig::default()).slew_mt_per_s[1];
    let scaled = |k: f64, slew: f32| {
        let mut axes = *Rig::default().axes();
        for pair in &mut axes {
            pair.l_h *= k;
        }
        let rig = Rig::new(axes).expect("a scaled rig is valid");
        let mut config = device_config(&rig);
        config.slew_mt_per_s = [slew; 3];
        (rig, config)
    };
    let slews = |y: f32, z: f32| {
        let mut config = device_config(&Rig::default());
        config.slew_mt_per_s[1] = y;
        config.slew_mt_per_s[2] = z;
        (Rig::default(), config)
    };
    let rigs = [
        ("default rig", scaled(1.0, nominal)),
        ("L x 0.5", scaled(0.5, nominal)),
        ("L x 2, slew 70 %", scaled(2.0, 0.7 * nominal)),
        ("z slew 20 % below y", slews(nominal, 0.8 * nominal)),
        ("y slew 20 % below z", slews(0.8 * nominal, nominal)),
    ];
    print!("{:<22}", "mm per period");
    for (name, _) in GAITS {
        print!(" | {name:>18}");
    }
    println!();
    let ideal = helmsman_sim::ideal::run(&scene, &program.segments, 0.0)?;
    let rows = std::iter::once(("ideal steps", advances(&program, &ideal, 0.0))).chain(
        rigs.into_iter()
            .map(|(name, (rig, config))| (name, full_path(&scene, &program, rig, config))),
    );
    for (name, row) in rows {
        print!("{name:<22}");
        match row {
            Ok(values) => values.iter().for_each(|v| print!(" | {v:>18.3}")),
            Err(e) => print!(" | {e}"),
        }
        println!();
    }
    Ok(())
}
