//! `hil-sim threshold`: the fields along body Y that switch a YS unit from
//! State \[0\] to \[1\] and back, from the folds of U_total − m_net · B (a
//! slow ramp), with the undamped step thresholds for comparison.

use serde::Serialize;

use super::energy::ModelArgs;
use crate::robot::unit::threshold::{quasi_static, step};
use crate::robot::unit::Unit;

/// Arguments of `hil-sim threshold`.
#[derive(clap::Args)]
pub struct Args {
    /// The unit's parameters.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The JSON document `hil-sim threshold --json` prints.
#[derive(Serialize)]
struct Report {
    /// Quasi-static +Y field switching \[0\] → \[1\] (mT).
    forward_mt: f64,
    /// Quasi-static −Y field magnitude switching \[1\] → \[0\] (mT).
    back_mt: f64,
    /// Smallest +Y step that can switch an undamped unit \[0\] → \[1\] (mT).
    step_forward_mt: f64,
    /// Smallest −Y step magnitude that can switch it back (mT).
    step_back_mt: f64,
}

/// Runs `hil-sim threshold`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let unit = Unit {
        params: args.model.params()?,
        ..Unit::ys()
    };
    let dir = [0.0, 1.0];
    let q = quasi_static(&unit, dir)?;
    let s = step(&unit, dir)?;
    let r = Report {
        forward_mt: q.forward_t * 1e3,
        back_mt: q.back_t * 1e3,
        step_forward_mt: s.forward_t * 1e3,
        step_back_mt: s.back_t * 1e3,
    };
    if args.json {
        say!("{}", serde_json::to_string(&r)?);
    } else {
        say!(
            "ramp: forward {:.3} mT, back -{:.3} mT; step (undamped): forward {:.3} mT, back -{:.3} mT",
            r.forward_mt, r.back_mt, r.step_forward_mt, r.step_back_mt
        );
    }
    Ok(())
}
