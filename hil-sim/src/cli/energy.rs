//! `hil-sim energy`: the kirigami unit's energy terms over the tilt angle,
//! its stationary points and the stiffness ratio of its two states. Also
//! holds the model flags that `critical` and `threshold` share.

use serde::Serialize;

use crate::robot::unit::{Kind, Unit, UnitParams};

/// The unit's parameters as flags, in the study's units. Unset flags keep
/// the defaults of [`UnitParams::default`] (the study's values with the
/// calibrated modulus).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Side beam length Le (mm).
    #[arg(long)]
    pub le: Option<f64>,
    /// Facet side Lx (mm).
    #[arg(long)]
    pub lx: Option<f64>,
    /// Hinge (slit) length Lc (mm).
    #[arg(long)]
    pub lc: Option<f64>,
    /// Hinge width Lt (mm).
    #[arg(long)]
    pub lt: Option<f64>,
    /// Unit height H (mm).
    #[arg(long)]
    pub h: Option<f64>,
    /// Side beam width (mm).
    #[arg(long)]
    pub beam_width: Option<f64>,
    /// Young's modulus E (MPa).
    #[arg(long)]
    pub e_mpa: Option<f64>,
    /// Poisson's ratio.
    #[arg(long)]
    pub nu: Option<f64>,
    /// Disk magnetisation M (A/m).
    #[arg(long)]
    pub m_a_per_m: Option<f64>,
    /// Disk volume V (cm³).
    #[arg(long)]
    pub v_cm3: Option<f64>,
}

impl ModelArgs {
    /// The parameters these flags describe, checked for physical sense.
    pub fn params(&self) -> anyhow::Result<UnitParams> {
        let mut p = UnitParams::default();
        let mm = |v: Option<f64>, dst: &mut f64| {
            if let Some(v) = v {
                *dst = v * 1e-3;
            }
        };
        mm(self.le, &mut p.le_m);
        mm(self.lx, &mut p.lx_m);
        mm(self.lc, &mut p.lc_m);
        mm(self.lt, &mut p.lt_m);
        mm(self.h, &mut p.h_m);
        mm(self.beam_width, &mut p.beam_width_m);
        if let Some(e) = self.e_mpa {
            p.e_pa = e * 1e6;
        }
        if let Some(nu) = self.nu {
            p.nu = nu;
        }
        if let Some(m) = self.m_a_per_m {
            p.m_a_per_m = m;
        }
        if let Some(v) = self.v_cm3 {
            p.v_m3 = v * 1e-6;
        }
        let positive = [
            ("--le", p.le_m),
            ("--lx", p.lx_m),
            ("--lc", p.lc_m),
            ("--lt", p.lt_m),
            ("--h", p.h_m),
            ("--beam-width", p.beam_width_m),
            ("--e-mpa", p.e_pa),
            ("--m-a-per-m", p.m_a_per_m),
            ("--v-cm3", p.v_m3),
        ];
        for (flag, v) in positive {
            anyhow::ensure!(v.is_finite() && v > 0.0, "{flag} must be positive, got {v}");
        }
        anyhow::ensure!(
            p.nu.is_finite() && p.nu > -1.0 && p.nu < 0.5,
            "--nu must lie in (-1, 0.5), got {}",
            p.nu
        );
        // Keep the derived dynamics consistent with the new geometry.
        Ok(p.with_derived_dynamics())
    }
}

/// Arguments of `hil-sim energy`.
#[derive(clap::Args)]
pub struct Args {
    /// The unit's parameters.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Grid spacing over 0..90 degrees.
    #[arg(long, default_value_t = 0.5)]
    pub step_deg: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// A stationary point in the output.
#[derive(Serialize)]
struct Point {
    theta_deg: f64,
    kind: Kind,
}

/// The JSON document `hil-sim energy --json` prints.
#[derive(Serialize)]
struct Report {
    theta_deg: Vec<f64>,
    u_total_j: Vec<f64>,
    u_b_j: Vec<f64>,
    u_h1_j: Vec<f64>,
    u_h2_j: Vec<f64>,
    stationary_points: Vec<Point>,
    stiffness_ratio: Option<f64>,
}

fn report(unit: &Unit, step_deg: f64) -> Report {
    let n = (90.0 / step_deg).round() as usize;
    let theta_deg: Vec<f64> = (0..=n).map(|i| 90.0 * i as f64 / n as f64).collect();
    let e: Vec<_> = theta_deg
        .iter()
        .map(|d| unit.energy(d.to_radians()))
        .collect();
    Report {
        u_total_j: e.iter().map(|e| e.total).collect(),
        u_b_j: e.iter().map(|e| e.u_b).collect(),
        u_h1_j: e.iter().map(|e| e.u_h1).collect(),
        u_h2_j: e.iter().map(|e| e.u_h2).collect(),
        theta_deg,
        stationary_points: unit
            .stationary_points()
            .into_iter()
            .map(|(t, kind)| Point {
                theta_deg: t.to_degrees(),
                kind,
            })
            .collect(),
        stiffness_ratio: unit.stiffness_ratio(),
    }
}

/// Runs `hil-sim energy`.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.step_deg.is_finite() && args.step_deg > 0.0 && args.step_deg <= 90.0,
        "--step-deg must lie in (0, 90]"
    );
    let unit = Unit {
        params: args.model.params()?,
        ..Unit::ys()
    };
    let r = report(&unit, args.step_deg);
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    println!("theta_deg  U_total_J  U_b_J  U_H1_J  U_H2_J (per element)");
    for i in 0..r.theta_deg.len() {
        println!(
            "{:7.2} {:.6e} {:.6e} {:.6e} {:.6e}",
            r.theta_deg[i], r.u_total_j[i], r.u_b_j[i], r.u_h1_j[i], r.u_h2_j[i]
        );
    }
    for p in &r.stationary_points {
        println!("stationary: {:.4} deg {:?}", p.theta_deg, p.kind);
    }
    match r.stiffness_ratio {
        Some(s) => println!("stiffness ratio State [1] / State [0]: {s:.3}"),
        None => println!("not bistable: no stiffness ratio"),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_shape_and_stationary_points() {
        let r = report(&Unit::ys(), 0.5);
        assert_eq!(r.theta_deg.len(), 181);
        assert_eq!(r.theta_deg[180], 90.0);
        assert!(r.u_total_j.iter().all(|v| v.is_finite()));
        let kinds: Vec<Kind> = r.stationary_points.iter().map(|p| p.kind).collect();
        assert_eq!(kinds, [Kind::Min, Kind::Max, Kind::Min]);
        // Refined: the barrier is not on the 0.5° grid.
        let b = r.stationary_points[1].theta_deg;
        assert!((b / 0.5 - (b / 0.5).round()).abs() > 1e-6);
        let json = serde_json::to_value(&r).unwrap();
        assert_eq!(json["stationary_points"][1]["kind"], "max");
        assert!(json["stiffness_ratio"].as_f64().unwrap() > 1.0);
    }

    #[test]
    fn flags_in_study_units() {
        let a = ModelArgs {
            lc: Some(0.3),
            e_mpa: Some(0.84),
            v_cm3: Some(0.5),
            ..ModelArgs::default()
        };
        let p = a.params().unwrap();
        assert!((p.lc_m - 0.3e-3).abs() < 1e-15);
        assert_eq!(p.e_pa, 0.84e6);
        assert!((p.v_m3 - 0.5e-6).abs() < 1e-18);
        let bad = ModelArgs {
            lt: Some(-1.0),
            ..ModelArgs::default()
        };
        assert!(bad.params().is_err());
    }
}
