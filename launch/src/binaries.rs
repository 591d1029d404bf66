//! Finding (and, in a source checkout, building) the binaries a stack names.
//!
//! The launcher looks for each binary next to its own executable (`target/release/` when run by
//! `cargo run --release -p launch`). In a checkout it first runs `cargo build` for the stack's
//! packages in the launcher's profile, so a stack never starts a stale binary; cargo has released
//! its build lock by the time `cargo run` executes us, so this nested build is safe.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Directory holding the launcher's own executable.
pub fn own_dir() -> PathBuf {
    std::env::current_exe().ok().and_then(|p| p.parent().map(Path::to_path_buf)).unwrap_or_else(|| PathBuf::from("."))
}

/// The workspace root this launcher was built from, if it is still there.
pub fn workspace_root() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?.to_path_buf();
    root.join("Cargo.toml").is_file().then_some(root)
}

/// The nested `cargo build` of `packages` (all their binaries) in `root`, release or dev. Not
/// `--quiet`: cargo's progress ("Compiling …" lines, or its progress bar on a terminal) goes to the
/// launcher's stderr, so a first run that compiles for minutes shows what it is doing.
pub fn build_command(root: &Path, packages: &[&str], release: bool) -> Command {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root).arg("build").arg("--bins");
    if release {
        cmd.arg("--release");
    }
    for p in packages {
        cmd.arg("-p").arg(p);
    }
    // stdout stays clean for the summary; cargo writes its progress to stderr, inherited.
    cmd.stdout(Stdio::null()).stderr(Stdio::inherit());
    cmd
}

/// The line printed before the nested build.
pub fn build_banner(packages: &[&str], release: bool) -> String {
    format!(
        "[launch] building the stack's binaries ({} profile: {}) with `cargo build`; the first build compiles the whole stack and takes minutes (--no-build skips this)",
        if release { "release" } else { "dev" },
        packages.join(", ")
    )
}

/// Build `packages` (all their binaries) in the profile of the launcher's own directory, showing
/// cargo's progress on stderr.
pub fn build(packages: &[&str]) -> Result<(), String> {
    let Some(root) = workspace_root() else { return Ok(()) };
    let release = own_dir().file_name().is_some_and(|n| n == "release");
    eprintln!("{}", build_banner(packages, release));
    let start = std::time::Instant::now();
    let status = build_command(&root, packages, release).status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("cargo build of {packages:?} failed ({status})"));
    }
    eprintln!("[launch] binaries ready in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nested_build_shows_cargo_progress_and_says_what_it_builds() {
        let cmd = build_command(Path::new("/ws"), &["record", "tracker"], true);
        let args: Vec<String> = cmd.get_args().map(|a| a.to_string_lossy().into_owned()).collect();
        assert_eq!(args, ["build", "--bins", "--release", "-p", "record", "-p", "tracker"]);
        assert!(!args.iter().any(|a| a == "--quiet" || a == "-q"), "cargo's progress must be shown: {args:?}");
        let banner = build_banner(&["record", "tracker"], true);
        assert!(banner.contains("release") && banner.contains("record, tracker"), "{banner}");
    }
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
