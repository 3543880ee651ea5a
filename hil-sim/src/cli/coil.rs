//! `hil-sim coil`: the default coil rig, as JSON or as a table.

use helmsman_protocol::limits::FIELD_LIMIT_MT;
use serde::Serialize;

use crate::coil::{Pair, Rig, Shape};

/// Arguments of `hil-sim coil`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Args {
    /// Print JSON (`{"axes":[...]}`) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One axis as `hil-sim coil --json` prints it (mm, ohm, H, mT/A).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisJson {
    /// `"x"`, `"y"` or `"z"`.
    pub axis: &'static str,
    /// `"circular"` or `"rectangular"`.
    pub shape: &'static str,
    /// Mean radius of a circular coil, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_mm: Option<f64>,
    /// Width of a rectangular coil, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width_mm: Option<f64>,
    /// Height of a rectangular coil, mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height_mm: Option<f64>,
    /// Distance between the two coils, mm.
    pub spacing_mm: f64,
    /// Turns per coil.
    pub turns: u32,
    /// Midpoint of the pair, mm.
    pub center_mm: [f64; 3],
    /// Unit vector of the pair's axis.
    pub normal: [f64; 3],
    /// Resistance of the pair, ohm.
    pub r_ohm: f64,
    /// Inductance of the pair, H.
    pub l_h: f64,
    /// Centre field per ampere, mT/A.
    pub mt_per_a: f64,
}

/// The whole document of `hil-sim coil --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigJson {
    /// The pairs, x, y, z.
    pub axes: Vec<AxisJson>,
}

impl AxisJson {
    /// The JSON view of one pair.
    pub fn new(pair: &Pair) -> Self {
        let (shape, radius_mm, width_mm, height_mm) = match pair.shape {
            Shape::Circular { radius_m } => ("circular", Some(radius_m * 1e3), None, None),
            Shape::Rectangular { width_m, height_m } => (
                "rectangular",
                None,
                Some(width_m * 1e3),
                Some(height_m * 1e3),
            ),
        };
        Self {
            axis: pair.axis.name(),
            shape,
            radius_mm,
            width_mm,
            height_mm,
            spacing_mm: pair.spacing_m * 1e3,
            turns: pair.turns,
            center_mm: pair.center_m.map(|c| c * 1e3),
            normal: pair.normal(),
            r_ohm: pair.r_ohm,
            l_h: pair.l_h,
            mt_per_a: pair.mt_per_a(),
        }
    }
}

impl RigJson {
    /// The JSON view of a rig.
    pub fn new(rig: &Rig) -> Self {
        Self {
            axes: rig.axes().iter().map(AxisJson::new).collect(),
        }
    }
}

/// The readable table: geometry, electrical values, and what each axis
/// needs to hold its field limit.
pub fn table(rig: &Rig) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "axis  shape        size_mm        spacing_mm  turns  R_ohm   L_mH    tau_ms  mT_per_A  V_supply  limit_mT  I_limit_A  V_hold_V"
    );
    for (pair, limit) in rig.axes().iter().zip(FIELD_LIMIT_MT) {
        let size = match pair.shape {
            Shape::Circular { radius_m } => format!("r {:.1}", radius_m * 1e3),
            Shape::Rectangular { width_m, height_m } => {
                format!("{:.1} x {:.1}", width_m * 1e3, height_m * 1e3)
            }
        };
        let shape = match pair.shape {
            Shape::Circular { .. } => "circular",
            Shape::Rectangular { .. } => "rectangular",
        };
        let i = pair.current_for_mt(f64::from(limit));
        let _ = writeln!(
            s,
            "{:<5} {:<12} {:<14} {:<11.1} {:<6} {:<7.3} {:<7.2} {:<7.1} {:<9.4} {:<9.0} {:<9.0} {:<10.2} {:.1}",
            pair.axis.name(),
            shape,
            size,
            pair.spacing_m * 1e3,
            pair.turns,
            pair.r_ohm,
            pair.l_h * 1e3,
            pair.tau_s() * 1e3,
            pair.mt_per_a(),
            pair.v_supply_v,
            limit,
            i,
            i * pair.r_ohm,
        );
    }
    s
}

/// Runs `hil-sim coil`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let rig = Rig::default();
    if args.json {
        say!("{}", serde_json::to_string(&RigJson::new(&rig))?);
    } else {
        crate::cli::print(format_args!("{}", table(&rig)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_exactly_the_documented_keys() {
        let v = serde_json::to_value(RigJson::new(&Rig::default())).unwrap();
        let axes = v["axes"].as_array().unwrap();
        assert_eq!(axes.len(), 3);
        let mut keys: Vec<_> = axes[0].as_object().unwrap().keys().cloned().collect();
        keys.sort();
        let mut want = vec![
            "axis",
            "shape",
            "radius_mm",
            "spacing_mm",
            "turns",
            "center_mm",
            "normal",
            "r_ohm",
            "l_h",
            "mt_per_a",
        ];
        want.sort();
        assert_eq!(keys, want);
        for (a, name) in axes.iter().zip(["x", "y", "z"]) {
            assert_eq!(a["axis"], name);
            assert_eq!(a["shape"], "circular");
        }
        assert_eq!(axes[1]["normal"], serde_json::json!([0.0, 1.0, 0.0]));
        let k = Rig::default().mt_per_a();
        assert_eq!(axes[2]["mt_per_a"].as_f64().unwrap(), k[2]);
    }

    #[test]
    fn rectangular_pairs_print_width_and_height() {
        let mut pair = Rig::default().axes()[0];
        pair.shape = Shape::Rectangular {
            width_m: 0.3,
            height_m: 0.2,
        };
        let v = serde_json::to_value(AxisJson::new(&pair)).unwrap();
        assert_eq!(v["shape"], "rectangular");
        assert!((v["width_mm"].as_f64().unwrap() - 300.0).abs() < 1e-9);
        assert!((v["height_mm"].as_f64().unwrap() - 200.0).abs() < 1e-9);
        assert!(v.get("radius_mm").is_none());
    }

    #[test]
    fn table_lists_every_axis() {
        let t = table(&Rig::default());
        assert_eq!(t.lines().count(), 4);
        for (line, name) in t.lines().skip(1).zip(["x ", "y ", "z "]) {
            assert!(line.starts_with(name), "{line}");
        }
    }
}
