//! `hil-sim critical`: the slit length Lc or hinge width Lt where the unit
//! becomes or stops being bistable, by a scan over the study's sweep and
//! bisection.

use serde::Serialize;

use super::energy::ModelArgs;
use crate::robot::unit::landscape::{critical, is_bistable, Param};

/// Arguments of `hil-sim critical`.
#[derive(clap::Args)]
pub struct Args {
    /// Which parameter to vary.
    #[arg(value_enum)]
    pub param: Param,
    /// The unit's other parameters.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Start of the search (mm); default the study's sweep (Lc 0.1, Lt 0.3).
    #[arg(long)]
    pub from: Option<f64>,
    /// End of the search (mm); default the study's sweep (Lc 0.7, Lt 1.5).
    #[arg(long)]
    pub to: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON document `hil-sim critical --json` prints.
#[derive(Serialize)]
struct Report {
    param: Param,
    critical_mm: f64,
    /// Whether the unit is bistable just above the critical value.
    bistable_above: bool,
}

/// Runs `hil-sim critical`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let p = args.model.params()?;
    let (lo, hi) = args.param.sweep();
    let lo = args.from.map_or(lo, |v| v * 1e-3);
    let hi = args.to.map_or(hi, |v| v * 1e-3);
    anyhow::ensure!(
        lo > 0.0 && hi > lo && hi.is_finite(),
        "need 0 < --from < --to"
    );
    let c = critical(&p, args.param, lo, hi).ok_or_else(|| {
        anyhow::anyhow!(
            "bistability does not change for {:?} between {} and {} mm (bistable throughout: {})",
            args.param,
            lo * 1e3,
            hi * 1e3,
            is_bistable(&args.param.set(&p, lo))
        )
    })?;
    let r = Report {
        param: args.param,
        critical_mm: c * 1e3,
        bistable_above: is_bistable(&args.param.set(&p, c * (1.0 + 1e-9))),
    };
    if args.json {
        say!("{}", serde_json::to_string(&r)?);
    } else {
        let how = if r.bistable_above {
            "appears"
        } else {
            "disappears"
        };
        say!(
            "{:?} = {:.6} mm: bistability {how} above it",
            r.param,
            r.critical_mm
        );
    }
    Ok(())
}
