//! `hil-sim bench`: the speed–accuracy table of every demonstration scene
//! (see [`crate::bench`]), as JSON or as Markdown tables.

use crate::bench::suite::{self, Plan, Report};

/// Arguments of `hil-sim bench`.
#[derive(clap::Args)]
pub struct Args {
    /// A smoke run: three steps, each scene's own field model, a coarser
    /// reference (well under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Print the report as JSON (one object; rows under `scenes[].rows`).
    #[arg(long)]
    pub json: bool,
    /// Only these scenes (repeatable; default all demonstrations).
    #[arg(long = "scene", value_name = "NAME")]
    pub scenes: Vec<String>,
}

/// Runs `hil-sim bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    for s in &args.scenes {
        if !suite::SCENES.iter().any(|(n, _)| n == s) {
            let names: Vec<_> = suite::SCENES.iter().map(|(n, _)| *n).collect();
            anyhow::bail!("no demonstration scene {s:?} (one of {})", names.join(", "));
        }
    }
    let plan = if args.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    let report = suite::run(&args.scenes, &plan, args.quick)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", markdown(&report));
    }
    Ok(())
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3e}"))
}

/// The report as Markdown: one table per scene, then the orders and the
/// L-path target.
pub fn markdown(report: &Report) -> String {
    let mut s = String::new();
    for sc in &report.scenes {
        s.push_str(&format!(
            "### {}\n\nfirmware path alone: {:.1} s simulated in {:.3} s of CPU ({:.3} s wall; rtf {:.0}); \
             reference: {} {} {} dt {:.3e} s, against twice its step: pos {:.2e} mm, \
             heading {:.2e} deg, switch {}; judged by {:?}; default on the front: {}\n\n",
            sc.scene,
            sc.firmware.sim_s,
            sc.firmware.cpu_s,
            sc.firmware.wall_s,
            sc.firmware.rtf,
            sc.reference.fidelity,
            sc.reference.integrator,
            sc.reference.field_model,
            sc.reference.dt_s,
            sc.reference.check_at_twice_dt.pos_err_mm,
            sc.reference.check_at_twice_dt.heading_err_deg,
            opt(sc.reference.check_at_twice_dt.switch_time_err_s),
            sc.metric,
            sc.default_on_front,
        ));
        s.push_str(
            "| path | tick_hz | fidelity | integrator | field | dt_s | rtf | rtf+fw | pos_err_mm | heading_err_deg | switch_time_err_s | energy_drift | front |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in &sc.rows {
            if let Some(e) = &r.error {
                s.push_str(&format!(
                    "| {} | {} | {} | {} | {} | {:.1e} | refused: {} | | | | | | |\n",
                    r.path, r.tick_hz, r.fidelity, r.integrator, r.field_model, r.dt_s, e
                ));
                continue;
            }
            let mark = match (r.default, r.pareto) {
                (true, true) => "default, front",
                (true, false) => "default",
                (false, true) => "front",
                _ => "",
            };
            let switch = if r.snaps_match == Some(false) {
                "snaps differ".to_string()
            } else {
                opt(r.switch_time_err_s)
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {:.1e} | {:.0} | {:.0} | {} | {} | {} | {} | {} |\n",
                r.path,
                r.tick_hz,
                r.fidelity,
                r.integrator_label(),
                r.field_model,
                r.dt_s,
                r.rtf,
                r.rtf_with_firmware,
                opt(r.pos_err_mm),
                opt(r.heading_err_deg),
                switch,
                opt(r.energy_drift),
                mark
            ));
        }
        for f in &sc.floor {
            s.push_str(&format!(
                "\nfloor at dt {:.1e} s: rtf {:.0}, world path rk4 uniform {:.0}: the world path takes {:.2}x the floor's time; \
                 they differ by pos {:.1e} mm, heading {:.1e} deg, switch {}\n",
                f.dt_s,
                f.floor_rtf,
                f.world_rtf,
                f.world_over_floor,
                f.agreement.pos_err_mm,
                f.agreement.heading_err_deg,
                if f.agreement.snaps_match { opt(f.agreement.switch_time_err_s) } else { "snaps differ".into() },
            ));
        }
        s.push_str("\nslope of error against dt: ");
        for o in &sc.orders {
            s.push_str(&format!(
                "{} ({}) {}; ",
                o.integrator,
                o.field_model,
                o.slope.map_or("-".into(), |v| format!("{v:.2}"))
            ));
        }
        s.push_str("\n\n");
    }
    s.push_str("### Integrator order on the unit's own equation\n\n| integrator | nominal | problem | measured slope |\n|---|---|---|---|\n");
    for o in &report.integrator_orders {
        s.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            o.integrator,
            o.nominal,
            o.problem,
            o.slope.map_or("-".into(), |v| format!("{v:.2}"))
        ));
    }
    if let Some(t) = &report.l_path_target {
        s.push_str(&format!(
            "\n### L-path target (rtf >= {}, pos_err <= {} mm)\n\nfirmware path alone: rtf {:.0}\n",
            t.rtf, t.pos_err_mm, t.firmware_rtf,
        ));
        for (what, rows) in [
            ("the world path", &t.met_by_world),
            (
                "the world path counting the firmware path",
                &t.met_with_firmware,
            ),
            ("the simulator", &t.met_by_simulator),
        ] {
            s.push_str(&format!("\nmet by {what}: {}\n", rows.len()));
            for m in rows {
                s.push_str(&format!(
                    "- {} {} {} dt {:.1e} at {} Hz: rtf {:.0}, pos_err {:.3} mm\n",
                    m.fidelity, m.integrator, m.field_model, m.dt_s, m.tick_hz, m.rtf, m.pos_err_mm
                ));
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    /// The quick bench of the smallest scene, as `--json` prints it: every
    /// row carries the fields with the right types. Timings are
    /// only checked to be numbers, never against a value.
    #[test]
    fn quick_bench_rows_have_the_documented_shape() {
        let report = suite::run(&["logic".to_string()], &Plan::quick(), true).unwrap();
        let json: Value = serde_json::from_str(&serde_json::to_string(&report).unwrap()).unwrap();
        assert_eq!(json["quick"], Value::Bool(true));
        let scenes = json["scenes"].as_array().unwrap();
        assert_eq!(scenes.len(), 1);
        let rows = scenes[0]["rows"].as_array().unwrap();
        // Three steps, two integrators and quasi-static, plus the simulator.
        assert!(rows.len() >= 10, "{} rows", rows.len());
        let number = |row: &Value, key: &str| {
            row[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{key} is not a number in {row}"))
        };
        for row in rows {
            assert_eq!(row["scene"], "logic");
            for key in ["fidelity", "integrator", "field_model", "path"] {
                assert!(row[key].is_string(), "{key} in {row}");
            }
            assert!(number(row, "dt_s") > 0.0);
            if !row["error"].is_null() {
                // A refused step: the reason is given, not a measurement.
                assert!(row["error"].is_string());
                continue;
            }
            assert!(number(row, "sim_s") > 8.0, "the whole script: {row}");
            for key in ["wall_s", "cpu_s", "rtf", "rtf_with_firmware"] {
                assert!(number(row, key) >= 0.0, "{key} in {row}");
            }
            for key in ["pos_err_mm", "heading_err_deg"] {
                let v = number(row, key);
                assert!(v.is_finite() && v >= 0.0, "{key} in {row}");
            }
            for key in ["switch_time_err_s", "energy_drift"] {
                let v = &row[key];
                assert!(
                    v.is_null() || v.as_f64().is_some_and(|v| v >= 0.0),
                    "{key}: {row}"
                );
            }
        }
        let paths: Vec<&str> = rows.iter().map(|r| r["path"].as_str().unwrap()).collect();
        assert_eq!(paths.iter().filter(|p| **p == "simulator").count(), 1);
        let defaults = rows
            .iter()
            .filter(|r| r["default"] == Value::Bool(true) && r["path"] == "world")
            .count();
        assert_eq!(defaults, 1, "the scene's own fidelity is one world row");
        // The reference is checked, and each integrator's order measured.
        assert!(number(&scenes[0]["reference"]["check_at_twice_dt"], "pos_err_mm") >= 0.0);
        let orders = json["integrator_orders"].as_array().unwrap();
        assert!(orders.iter().any(|o| o["integrator"] == "rk4"));
        assert!(orders.iter().any(|o| o["integrator"] == "sdirk2"));
        // No L-path row in a logic-only run.
        assert!(json["l_path_target"].is_null());
    }
}
