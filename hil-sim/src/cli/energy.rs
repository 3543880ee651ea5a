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
        // Each flag as written (mm, MPa, cm³) and as converted: a refusal
        // quotes the value the user typed, not its SI form.
        let positive = [
            ("--le", self.le, p.le_m),
            ("--lx", self.lx, p.lx_m),
            ("--lc", self.lc, p.lc_m),
            ("--lt", self.lt, p.lt_m),
            ("--h", self.h, p.h_m),
            ("--beam-width", self.beam_width, p.beam_width_m),
            ("--e-mpa", self.e_mpa, p.e_pa),
            ("--m-a-per-m", self.m_a_per_m, p.m_a_per_m),
            ("--v-cm3", self.v_cm3, p.v_m3),
        ];
        for (flag, given, si) in positive {
            if let Some(v) = given {
                let v_text = crate::sweep::format_value(v);
                anyhow::ensure!(
                    v.is_finite() && v > 0.0,
                    "{flag} must be positive, got {v_text}"
                );
                // Positive as written, but zero or infinite once in SI units.
                anyhow::ensure!(
                    si.is_finite() && si > 0.0,
                    "{flag} {v_text} is out of the range a number can hold in SI units"
                );
            }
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
    /// Grid spacing over 0..90 degrees, from 0.001 (90 001 rows) to 90.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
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

/// The finest `--step-deg`: 90 001 rows, a table still printed in well under
/// a second; a finer one would only hold more of the same smooth curves
/// (and at 1e-300 more rows than memory holds).
pub const MIN_STEP_DEG: f64 = 1e-3;

/// Checks `--step-deg` against [`MIN_STEP_DEG`]..=90.
fn check_step(step_deg: f64) -> anyhow::Result<()> {
    anyhow::ensure!(
        step_deg.is_finite() && (MIN_STEP_DEG..=90.0).contains(&step_deg),
        "--step-deg must lie in [{MIN_STEP_DEG}, 90] degrees (at most {} rows), got {}",
        (90.0 / MIN_STEP_DEG).round() as u64 + 1,
        crate::sweep::format_value(step_deg)
    );
    Ok(())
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
    check_step(args.step_deg)?;
    let unit = Unit {
        params: args.model.params()?,
        ..Unit::ys()
    };
    let r = report(&unit, args.step_deg);
    if args.json {
        say!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    say!("theta_deg  U_total_J  U_b_J  U_H1_J  U_H2_J (per element)");
    for i in 0..r.theta_deg.len() {
        say!(
            "{:7.2} {:.6e} {:.6e} {:.6e} {:.6e}",
            r.theta_deg[i],
            r.u_total_j[i],
            r.u_b_j[i],
            r.u_h1_j[i],
            r.u_h2_j[i]
        );
    }
    for p in &r.stationary_points {
        say!("stationary: {:.4} deg {:?}", p.theta_deg, p.kind);
    }
    match r.stiffness_ratio {
        Some(s) => say!("stiffness ratio State [1] / State [0]: {s:.3}"),
        None => say!("not bistable: no stiffness ratio"),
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
        let e = bad.params().unwrap_err().to_string();
        assert!(e.contains("--lt must be positive, got -1"), "{e}");
        let tiny = ModelArgs {
            lt: Some(1e-322),
            ..ModelArgs::default()
        };
        let e = tiny.params().unwrap_err().to_string();
        assert!(e.contains("--lt 1e-322"), "{e}");
    }

    #[test]
    fn the_step_keeps_the_table_to_a_sane_size() {
        for ok in [MIN_STEP_DEG, 0.5, 90.0] {
            check_step(ok).unwrap();
        }
        for bad in [1e-300, 1e-7, 0.0, -1.0, 90.5, f64::NAN, f64::INFINITY] {
            let e = check_step(bad).unwrap_err().to_string();
            assert!(e.contains("[0.001, 90]") && e.contains("90001 rows"), "{e}");
        }
        assert_eq!(report(&Unit::ys(), MIN_STEP_DEG).theta_deg.len(), 90_001);
    }
}
