//! `hil-sim coil` (not written yet).

/// Arguments of `hil-sim coil`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs `hil-sim coil`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`hil-sim coil` is not available yet")
}
