//! Finding (and, in a source checkout, building) the binaries a stack names.
//!
//! The launcher looks for each binary next to its own executable (`target/release/` when run by
//! `cargo run --release -p launch`). In a checkout it first runs `cargo build` for the stack's
//! packages in the launcher's profile, so a stack never starts a stale binary; cargo has released
//! its build lock by the time `cargo run` executes us, so this nested build is safe.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Directory holding the launcher's own executable.
pub fn own_dir() -> PathBuf {
    std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)).unwrap_or_else(|| PathBuf::from("."))
}

/// The workspace root this launcher was built from, if it is still there.
pub fn workspace_root() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?.to_path_buf();
    root.join("Cargo.toml").is_file().then_some(root)
}

/// Build `packages` (all their binaries) in the profile of the launcher's own directory.
pub fn build(packages: &[&str]) -> Result<(), String> {
    let Some(root) = workspace_root() else { return Ok(()) };
    let release = own_dir().file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(&root).arg("build").arg("--bins").arg("--quiet");
    if release {
        cmd.arg("--release");
    }
    for p in packages {
        cmd.arg("-p").arg(p);
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    status.success().then_some(()).ok_or_else(|| format!("cargo build of {packages:?} failed ({status})"))
}

/// Path of binary `bin`, which must exist next to the launcher.
pub fn locate(bin: &str) -> Result<PathBuf, String> {
    let p = own_dir().join(bin);
    if p.is_file() {
        Ok(p)
    } else {
        Err(format!("binary `{bin}` not found in {} (build it, or run the launcher from a checkout)", own_dir().display()))
    }
}
