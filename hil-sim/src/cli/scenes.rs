//! `hil-sim scenes`: the built-in scenes with their descriptions.

use serde::Serialize;

use crate::scenes::BUILTIN;

/// Arguments of `hil-sim scenes`.
#[derive(clap::Args)]
pub struct Args {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One built-in scene, as `--json` prints it.
#[derive(Serialize)]
struct Entry {
    /// The name `--scene` takes.
    name: String,
    /// What the scene shows.
    description: String,
    /// The models it builds.
    models: Vec<String>,
}

/// Runs `hil-sim scenes`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut entries = Vec::new();
    for (name, _) in BUILTIN {
        let scene = crate::scenes::load(name)?;
        entries.push(Entry {
            name: name.to_string(),
            description: scene
                .description
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" "),
            models: scene
                .models
                .iter()
                .map(|m| format!("{m:?}").to_lowercase())
                .collect(),
        });
    }
    if args.json {
        say!("{}", serde_json::to_string_pretty(&entries)?);
    } else {
        for e in &entries {
            say!("{:<10} {}", e.name, e.description);
        }
    }
    Ok(())
}
