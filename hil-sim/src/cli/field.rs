//! `hil-sim field` (not written yet).

/// Arguments of `hil-sim field`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim field`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim field` is not available yet")
}
