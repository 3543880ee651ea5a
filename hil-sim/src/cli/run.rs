//! `hil-sim run` (not written yet).

/// Arguments of `hil-sim run`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim run` is not available yet")
}
