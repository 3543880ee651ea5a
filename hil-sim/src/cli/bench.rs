//! `hil-sim bench` (not written yet).

/// Arguments of `hil-sim bench`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim bench`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim bench` is not available yet")
}
