//! `hil-sim field`: the default rig's field at given points for given
//! pair currents.

use serde::Serialize;

use crate::coil::{FieldModel, Rig};

/// The field model, as the command line spells it.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Model {
    /// Biot-Savart of every coil at the point.
    #[default]
    Exact,
    /// The centre field, the same at every point.
    Uniform,
}

impl From<Model> for FieldModel {
    fn from(m: Model) -> Self {
        match m {
            Model::Exact => FieldModel::Exact,
            Model::Uniform => FieldModel::Uniform,
        }
    }
}

/// Arguments of `hil-sim field`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Pair currents in A (the current in each turn), x, y, z.
    #[arg(long, value_name = "IX,IY,IZ", value_parser = parse_currents, allow_hyphen_values = true)]
    pub current: [f64; 3],
    /// A point in mm, rig frame; repeat the flag for several points.
    #[arg(long = "at", value_name = "X,Y,Z", required = true, value_parser = parse_point, allow_hyphen_values = true)]
    pub at: Vec<[f64; 3]>,
    /// Field model.
    #[arg(long, value_enum, default_value_t = Model::Exact)]
    pub model: Model,
    /// Print JSON (`{"points":[...]}`) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Parses three comma-separated finite numbers; `what` names them in errors.
fn parse_triple(s: &str, what: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected 3 comma-separated numbers ({what}), got {} in {s:?}",
            parts.len()
        ));
    }
    let mut out = [0.0; 3];
    for (k, (dst, part)) in out.iter_mut().zip(&parts).enumerate() {
        let v: f64 = part
            .parse()
            .map_err(|_| format!("{} of {what}: {part:?} is not a number", ordinal(k)))?;
        if !v.is_finite() {
            return Err(format!("{} of {what}: {part:?} is not finite", ordinal(k)));
        }
        *dst = v;
    }
    Ok(out)
}

fn ordinal(k: usize) -> &'static str {
    ["first", "second", "third"][k]
}

/// `--current IX,IY,IZ` (A).
pub fn parse_currents(s: &str) -> Result<[f64; 3], String> {
    parse_triple(s, "IX,IY,IZ")
}

/// `--at X,Y,Z` (mm).
pub fn parse_point(s: &str) -> Result<[f64; 3], String> {
    parse_triple(s, "X,Y,Z")
}

/// One point of `hil-sim field --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointJson {
    /// The point, mm.
    pub at_mm: [f64; 3],
    /// The field there, mT.
    pub b_mt: [f64; 3],
}

/// The whole document of `hil-sim field --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldJson {
    /// The points in the order given.
    pub points: Vec<PointJson>,
}

/// The field of `rig` at each point (mm) for `currents_a`, in mT.
pub fn evaluate(
    rig: &Rig,
    currents_a: [f64; 3],
    points_mm: &[[f64; 3]],
    model: FieldModel,
) -> FieldJson {
    let points = points_mm
        .iter()
        .map(|&at_mm| {
            let b = rig.field_t(currents_a, at_mm.map(|c| c * 1e-3), model);
            PointJson {
                at_mm,
                b_mt: b.map(|c| c * 1e3),
            }
        })
        .collect();
    FieldJson { points }
}

/// The readable table of [`evaluate`]'s result.
pub fn table(field: &FieldJson) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>10} {:>10} {:>10}   {:>12} {:>12} {:>12} {:>12}",
        "x_mm", "y_mm", "z_mm", "bx_mT", "by_mT", "bz_mT", "|b|_mT"
    );
    for p in &field.points {
        let [x, y, z] = p.at_mm;
        let [bx, by, bz] = p.b_mt;
        let n = (bx * bx + by * by + bz * bz).sqrt();
        let _ = writeln!(
            s,
            "{x:>10.3} {y:>10.3} {z:>10.3}   {bx:>12.6} {by:>12.6} {bz:>12.6} {n:>12.6}"
        );
    }
    s
}

/// Runs `hil-sim field`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let rig = Rig::default();
    let field = evaluate(&rig, args.current, &args.at, args.model.into());
    if args.json {
        say!("{}", serde_json::to_string(&field)?);
    } else {
        crate::cli::print(format_args!("{}", table(&field)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cmd {
        #[command(flatten)]
        args: Args,
    }

    fn parse(argv: &[&str]) -> Result<Args, clap::Error> {
        Cmd::try_parse_from(std::iter::once("field").chain(argv.iter().copied())).map(|c| c.args)
    }

    #[test]
    fn parses_currents_points_and_model() {
        let a = parse(&[
            "--current",
            "1,-2.5,0",
            "--at",
            "-10,0,5",
            "--at",
            "0, 0, 0",
            "--model",
            "uniform",
            "--json",
        ])
        .unwrap();
        assert_eq!(a.current, [1.0, -2.5, 0.0]);
        assert_eq!(a.at, vec![[-10.0, 0.0, 5.0], [0.0; 3]]);
        assert_eq!(a.model, Model::Uniform);
        assert!(a.json);
        let a = parse(&["--current", "0,0,0", "--at", "1,2,3"]).unwrap();
        assert_eq!(a.model, Model::Exact);
    }

    #[test]
    fn malformed_input_says_what_was_wrong() {
        let e = parse_currents("1,2").unwrap_err();
        assert!(e.contains("expected 3") && e.contains("got 2"), "{e}");
        let e = parse_point("1,abc,3").unwrap_err();
        assert!(e.contains("second") && e.contains("\"abc\""), "{e}");
        let e = parse_point("1,2,inf").unwrap_err();
        assert!(e.contains("third") && e.contains("not finite"), "{e}");
        assert!(parse_currents("1,2,3,4").unwrap_err().contains("got 4"));
        assert!(parse(&["--current", "1,2,3"]).is_err(), "--at is required");
        assert!(parse(&["--current", "1,2,3", "--at", "0,0,0", "--model", "fast"]).is_err());
    }

    #[test]
    fn evaluates_in_mm_and_mt() {
        let rig = Rig::default();
        let k = rig.mt_per_a();
        let f = evaluate(
            &rig,
            [2.0, 0.0, -1.0],
            &[[0.0; 3], [50.0, 30.0, 15.0]],
            FieldModel::Exact,
        );
        assert_eq!(f.points.len(), 2);
        let b0 = f.points[0].b_mt;
        assert!((b0[0] - 2.0 * k[0]).abs() < 1e-12);
        assert!(b0[1].abs() < 1e-15);
        assert!((b0[2] + k[2]).abs() < 1e-12);
        // Off centre the exact field is that of the rig at the point in metres.
        let want = rig.field_t([2.0, 0.0, -1.0], [0.05, 0.03, 0.015], FieldModel::Exact);
        for (got, want) in f.points[1].b_mt.iter().zip(want) {
            assert!((got - want * 1e3).abs() < 1e-12);
        }
        let v = serde_json::to_value(&f).unwrap();
        assert_eq!(
            v["points"][1]["at_mm"],
            serde_json::json!([50.0, 30.0, 15.0])
        );
        assert!(v["points"][1]["b_mt"].as_array().unwrap().len() == 3);
        assert_eq!(table(&f).lines().count(), 3);
    }
}
