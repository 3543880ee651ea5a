//! `hil-sim critical` (not written yet).

/// Arguments of `hil-sim critical`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim critical`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim critical` is not available yet")
}
