//! Where the build puts the artifacts the suite runs.

use std::path::PathBuf;

/// The repository root (the parent of this crate's directory).
pub fn repo_root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map(PathBuf::from).unwrap_or(here)
}

/// The QEMU firmware image as `scripts/build-firmware` leaves it, unless
/// `HELMSMAN_QEMU_IMAGE` names another one.
pub fn qemu_image() -> PathBuf {
    if let Some(path) = std::env::var_os("HELMSMAN_QEMU_IMAGE") {
        return PathBuf::from(path);
    }
    repo_root()
        .join("firmware/boards/qemu-lm3s6965/target/thumbv7m-none-eabi/release/helmsman-qemu")
}

/// The `hil-sim` binary, unless `HELMSMAN_HIL_SIM` names another one.
///
/// Cargo does not hand a test the binaries of its dependencies, so this
/// looks beside the test executable's own profile directory
/// (`target/<profile>/deps/..`), where `cargo build -p helmsman-sim` puts it
/// when both use the same target directory.
pub fn hil_sim_binary() -> PathBuf {
    if let Some(path) = std::env::var_os("HELMSMAN_HIL_SIM") {
        return PathBuf::from(path);
    }
    let exe = std::env::current_exe().unwrap_or_default();
    // target/<profile>/deps/conformance-<hash> -> target/<profile>/hil-sim
    exe.parent()
        .and_then(|deps| deps.parent())
        .map(|profile| profile.join("hil-sim"))
        .unwrap_or_else(|| PathBuf::from("hil-sim"))
}
