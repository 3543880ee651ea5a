//! `helmsman run --plot --record` against `hil-sim serve`: the plot draws
//! the field of the measured currents over the setpoints, and the
//! recording carries the coil constants that field is computed with.

mod common;

use common::{binary, helmsman, out_dir, run_args, text, Csv, Sim};
use helmsman_host::plot::{field_of_currents, MEASURED_LABEL};

#[test]
fn run_plot_draws_the_measured_field_from_the_recorded_constants() {
    let sim = Sim::serve(&["--tcp", "127.0.0.1:0"]);
    let dir = out_dir("cli-plot");
    let script = dir.join("hold.toml");
    std::fs::write(
        &script,
        "[[step]]\nlabel = \"hold\"\nduration = \"0.6 s\"\nx = \"10 mT\"\ny = \"-8 mT\"\n",
    )
    .unwrap();
    let record = dir.join("telemetry.csv");
    let plot = dir.join("fields.svg");
    let o = helmsman(&run_args(
        &script,
        &sim.port,
        record.to_str().unwrap(),
        Some(&plot),
    ));
    assert!(o.status.success(), "{}", text(&o));
    let info = helmsman(&["info", "--port", &sim.port, "--json"]);
    assert!(info.status.success(), "{}", text(&info));
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    sim.finish();

    // The simulator senses its currents, so each field panel has the
    // measured series and its legend.
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert_eq!(svg.matches(MEASURED_LABEL).count(), 3, "{}", text(&o));

    // The recorded constants are the simulated rig's own.
    let recorded = std::fs::read_to_string(&record).unwrap();
    let line = recorded
        .lines()
        .find_map(|l| l.strip_prefix("# coil constants: "))
        .unwrap_or_else(|| panic!("no coil constants in\n{recorded}"));
    let k: Vec<f32> = line
        .strip_suffix(" mT/A (x,y,z)")
        .unwrap_or_else(|| panic!("{line}"))
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let k = [k[0], k[1], k[2]];
    let rig = std::process::Command::new(binary("hil-sim"))
        .args(["coil", "--json"])
        .output()
        .unwrap();
    let rig: serde_json::Value = serde_json::from_slice(&rig.stdout).unwrap();
    for (i, &ki) in k.iter().enumerate() {
        let want = rig["axes"][i]["mt_per_a"].as_f64().unwrap() as f32;
        assert_eq!(ki, want, "axis {i}: {line}");
        let shown = info["coil_constant_mt_per_a"][["x", "y", "z"][i]].as_f64();
        assert_eq!(shown.map(|v| v as f32), Some(want), "{info:#}");
    }

    // The measured series, I × k from the recording, follows the held
    // setpoint once the slew and the current loop have settled: the last
    // samples of the hold, within 2 % of the field.
    let csv = Csv::read(&record);
    let b: Vec<[f64; 3]> = zip3(&csv, ["bx_mt", "by_mt", "bz_mt"]);
    let i: Vec<[f64; 3]> = zip3(&csv, ["ix_a", "iy_a", "iz_a"]);
    let held: Vec<usize> = (0..b.len())
        .filter(|&n| b[n] == [10.0, -8.0, 0.0])
        .collect();
    assert!(held.len() >= 20, "{} samples at the hold", held.len());
    for &n in &held[held.len() - 10..] {
        let current = i[n].map(|v| v as f32);
        let measured = field_of_currents(current, k);
        for axis in 0..3 {
            assert_eq!(measured[axis], current[axis] * k[axis]);
            let set = b[n][axis] as f32;
            assert!(
                (measured[axis] - set).abs() <= 0.02 * set.abs() + 0.05,
                "sample {n} axis {axis}: measured {} mT for {set} mT",
                measured[axis]
            );
        }
    }
}

/// Three columns of `csv`, row by row.
fn zip3(csv: &Csv, names: [&str; 3]) -> Vec<[f64; 3]> {
    let [x, y, z] = names.map(|c| csv.f64s(c));
    (0..x.len()).map(|n| [x[n], y[n], z[n]]).collect()
}
