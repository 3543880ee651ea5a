//! The built-in scenes (the files of `hil-sim/scenes/`, compiled in so that
//! the binary works from any directory) and loading a scene by name or path.

use anyhow::Context as _;

use crate::scene::Scene;

/// Every built-in scene: its name and its TOML text.
pub const BUILTIN: [(&str, &str); 9] = [
    ("coil-only", include_str!("../scenes/coil-only.toml")),
    ("switching", include_str!("../scenes/switching.toml")),
    ("crawl", include_str!("../scenes/crawl.toml")),
    ("rotate", include_str!("../scenes/rotate.toml")),
    ("l-path", include_str!("../scenes/l-path.toml")),
    ("swim", include_str!("../scenes/swim.toml")),
    ("push", include_str!("../scenes/push.toml")),
    ("stent", include_str!("../scenes/stent.toml")),
    ("logic", include_str!("../scenes/logic.toml")),
];

/// Loads a built-in scene by name, or else a scene file by path.
pub fn load(name_or_path: &str) -> anyhow::Result<Scene> {
    if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
        return Scene::from_toml(text).with_context(|| format!("built-in scene {name_or_path}"));
    }
    let path = std::path::Path::new(name_or_path);
    if !path.exists() {
        let names: Vec<_> = BUILTIN.iter().map(|(n, _)| *n).collect();
        anyhow::bail!(
            "no scene {name_or_path:?}: not a built-in scene ({}) and no such file",
            names.join(", ")
        );
    }
    let text = Scene::read_text(path)?;
    Scene::from_toml(&text).with_context(|| {
        format!(
            "in scene file {}",
            crate::cli::shown(&path.display().to_string())
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_scene_parses_and_is_named_after_its_file() {
        for (name, text) in BUILTIN {
            let scene = Scene::from_toml(text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(scene.name, name);
        }
    }

    #[test]
    fn unknown_scene_names_the_choices() {
        let e = load("no-such-scene").unwrap_err().to_string();
        assert!(e.contains("l-path") && e.contains("no-such-scene"), "{e}");
    }
}
