//! `hil-sim threshold` (not written yet).

/// Arguments of `hil-sim threshold`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim threshold`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim threshold` is not available yet")
}
