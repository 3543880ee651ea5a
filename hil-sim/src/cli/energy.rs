//! `hil-sim energy` (not written yet).

/// Arguments of `hil-sim energy`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim energy`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim energy` is not available yet")
}
