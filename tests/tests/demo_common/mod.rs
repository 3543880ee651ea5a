//! What the demonstration tests share: an example gait script run through
//! the full path (firmware core with its slew limit and current loop, the
//! R-L coils, the robot world), either offline with `hil-sim run` or over a
//! pseudo-terminal with `hil-sim serve` and `helmsman run`, and what the run
//! left behind.

#![allow(dead_code)] // each test file uses a different part

use crate::common::{binary, helmsman, out_dir, repo, text, Csv, Sim};

/// Control ticks per second of the simulated device (from its `Info`).
pub const TICK_HZ: f64 = 10_000.0;

/// The workspace of the rig, mm: x in [-60, 60], y in [-40, 40].
pub const WORKSPACE_MM: [[f64; 2]; 2] = [[-60.0, 60.0], [-40.0, 40.0]];

/// The device's field limits per axis, mT (`FIELD_LIMIT_MT`).
pub const LIMITS_MT: [f64; 3] = [30.0, 25.0, 15.0];

/// One switch of one module, from `switches.csv`, in program time.
#[derive(Debug, Clone, PartialEq)]
pub struct Switch {
    /// Program time of the switch, s.
    pub t: f64,
    /// Index of the module (0 is `m0` in `trajectory.csv`).
    pub module: usize,
    /// State before and after.
    pub from: u8,
    /// State after.
    pub to: u8,
    /// Field along the module's switching axis at the switch, mT.
    pub b_axis_mt: f64,
    /// The model's slow-ramp threshold for this direction, mT (negative for
    /// a switch back).
    pub threshold_mt: f64,
    /// The switching axis, e.g. "body +Y".
    pub axis: String,
}

/// A demonstration run and what it left behind.
pub struct Outcome {
    /// `trajectory.csv` of the simulator.
    pub trajectory: Csv,
    /// Every switch, in time order.
    pub switches: Vec<Switch>,
    /// What the simulator printed (its `switch:` lines among them).
    pub stdout: String,
    /// Simulated time at which the program started (its tick 0), s.
    pub start_s: f64,
    /// The directory with the run's files.
    pub dir: std::path::PathBuf,
}

impl Outcome {
    /// `hil-sim run --scene NAME --gait examples/NAME.toml`.
    pub fn offline(name: &str) -> Outcome {
        let dir = out_dir(&format!("run-{name}"));
        let script = repo().join(format!("examples/{name}.toml"));
        let o = std::process::Command::new(binary("hil-sim"))
            .args(["run", "--scene", name, "--gait"])
            .arg(&script)
            .arg("--out")
            .arg(&dir)
            .current_dir(repo())
            .output()
            .expect("start hil-sim run");
        assert!(o.status.success(), "hil-sim run {name}: {}", text(&o));
        // `hil-sim run` uploads the program through the device's protocol
        // engine at tick 0, one tick per request: it runs from the first
        // milliseconds, before the first 10 ms record.
        let coils = Csv::read(&dir.join("coils.csv"));
        assert_eq!(
            coils.rows[0][coils.col("state")],
            "Running",
            "{name}: the program runs from the first record on"
        );
        Outcome::read(dir, String::from_utf8_lossy(&o.stdout).into_owned(), 0.0)
    }

    /// `helmsman run examples/NAME.toml` against `hil-sim serve --scene
    /// NAME` over a pseudo-terminal, as a user runs it; the recorded
    /// telemetry must equal `helmsman preview` of the script.
    pub fn served(name: &str) -> Outcome {
        let dir = out_dir(&format!("serve-{name}"));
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
        telemetry_matches_preview(name, &telemetry);
        let (t, tick) = (telemetry.f64s("t_s"), telemetry.f64s("tick"));
        let start_s = tick[0] / TICK_HZ - t[0];
        Outcome::read(dir, String::new(), start_s)
    }

    fn read(dir: std::path::PathBuf, stdout: String, start_s: f64) -> Outcome {
        let trajectory = Csv::read(&dir.join("trajectory.csv"));
        let sw = Csv::read(&dir.join("switches.csv"));
        let f = |row: &[String], c: &str| -> f64 {
            row[sw.col(c)]
                .parse()
                .unwrap_or_else(|_| panic!("switches.csv {c}: {:?}", row[sw.col(c)]))
        };
        let switches = sw
            .rows
            .iter()
            .map(|r| Switch {
                t: f(r, "t_s") - start_s,
                module: f(r, "module") as usize,
                from: f(r, "from") as u8,
                to: f(r, "to") as u8,
                b_axis_mt: f(r, "b_axis_mt"),
                threshold_mt: f(r, "threshold_mt"),
                axis: r[sw.col("axis")].clone(),
            })
            .collect();
        Outcome {
            trajectory,
            switches,
            stdout,
            start_s,
            dir,
        }
    }

    /// Program time of every trajectory row, s.
    pub fn times(&self) -> Vec<f64> {
        self.trajectory
            .f64s("t_s")
            .iter()
            .map(|t| t - self.start_s)
            .collect()
    }

    /// The trajectory row nearest program time `t` (s).
    pub fn at(&self, t: f64) -> usize {
        let ts = self.times();
        (0..ts.len())
            .min_by(|&a, &b| (ts[a] - t).abs().total_cmp(&(ts[b] - t).abs()))
            .expect("trajectory has rows")
    }

    /// A column's value at program time `t`.
    pub fn value(&self, column: &str, t: f64) -> f64 {
        self.trajectory.f64s(column)[self.at(t)]
    }

    /// Change of a column between program times `a` and `b`.
    pub fn delta(&self, column: &str, a: f64, b: f64) -> f64 {
        self.value(column, b) - self.value(column, a)
    }

    /// The states of modules 0..n at every row, run-length compressed: the
    /// sequence of global states the run went through.
    pub fn state_sequence(&self, n: usize) -> Vec<String> {
        let cols: Vec<Vec<f64>> = (0..n)
            .map(|i| self.trajectory.f64s(&format!("m{i}_state")))
            .collect();
        let mut seq: Vec<String> = Vec::new();
        for k in 0..cols[0].len() {
            let code: String = cols.iter().map(|c| format!("{}", c[k] as u8)).collect();
            if seq.last() != Some(&code) {
                seq.push(code);
            }
        }
        seq
    }

    /// Every module stays inside the workspace and every field the robot
    /// felt inside the device's limits, at every row.
    pub fn stays_in_the_workspace_and_the_limits(&self, modules: usize) {
        for i in 0..modules {
            for (axis, range) in ["x", "y"].iter().zip(WORKSPACE_MM) {
                for v in self.trajectory.f64s(&format!("m{i}_{axis}_mm")) {
                    assert!(
                        (range[0]..=range[1]).contains(&v),
                        "module {i} left the workspace: {axis} = {v} mm"
                    );
                }
            }
        }
        for (axis, limit) in ["bx_mt", "by_mt", "bz_mt"].iter().zip(LIMITS_MT) {
            let peak = self
                .trajectory
                .f64s(axis)
                .iter()
                .fold(0.0f64, |a, &b| a.max(b.abs()));
            assert!(peak <= limit, "{axis} reached {peak} mT, limit {limit}");
        }
    }

    /// The largest magnitude of a column between program times `a` and `b`.
    pub fn peak(&self, column: &str, a: f64, b: f64) -> f64 {
        let ts = self.times();
        self.trajectory
            .f64s(column)
            .iter()
            .zip(&ts)
            .filter(|(_, t)| (a..=b).contains(*t))
            .fold(0.0f64, |m, (v, _)| m.max(v.abs()))
    }
}

/// Every telemetry sample while the program runs equals the preview's
/// setpoint at the same tick, to the last printed digit.
fn telemetry_matches_preview(name: &str, telemetry: &Csv) {
    let script = repo().join(format!("examples/{name}.toml"));
    let o = helmsman(&["preview", &script.to_string_lossy(), "--csv"]);
    assert!(o.status.success(), "preview {name}: {}", text(&o));
    let preview = Csv::parse(&String::from_utf8_lossy(&o.stdout));
    let state = telemetry.col("state");
    let t = telemetry.f64s("t_s");
    let mut compared = 0;
    for (i, row) in telemetry.rows.iter().enumerate() {
        if row[state] != "Running" {
            continue;
        }
        let k = (t[i] * TICK_HZ).round() as usize;
        let Some(p) = preview.rows.get(k) else {
            continue;
        };
        for axis in ["bx_mt", "by_mt", "bz_mt"] {
            let got: f64 = row[telemetry.col(axis)].parse().unwrap();
            let want: f64 = p[preview.col(axis)].parse().unwrap();
            assert_eq!(
                got, want,
                "{name}: {axis} at program tick {k}: telemetry {got}, preview {want}"
            );
        }
        compared += 1;
    }
    assert!(
        compared * 2 > telemetry.rows.len(),
        "{name}: only {compared} of {} telemetry rows were compared",
        telemetry.rows.len()
    );
}

/// The slow-ramp switching fields of `hil-sim threshold --json` (a YS unit
/// along body +Y), mT: forward and back (magnitude).
pub fn thresholds_mt() -> (f64, f64) {
    let o = std::process::Command::new(binary("hil-sim"))
        .args(["threshold", "--json"])
        .output()
        .expect("start hil-sim threshold");
    assert!(o.status.success(), "hil-sim threshold: {}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("threshold JSON");
    (
        v["forward_mt"].as_f64().expect("forward_mt"),
        v["back_mt"].as_f64().expect("back_mt"),
    )
}
