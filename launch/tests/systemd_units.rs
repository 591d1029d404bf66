//! The generated systemd units, checked by systemd itself where `systemd-analyze` exists:
//! `verify --recursive-errors=yes` naming every unit of every shipped stack (ExecStart= binaries
//! pointed at this build's directory, so verify also checks that they exist and are executable),
//! and `security --offline=yes` below [`EXPOSURE_THRESHOLD`] for every service.
//!
//! Without systemd-analyze (no `systemd` package) both tests print why and pass.

use std::path::{Path, PathBuf};
use std::process::Command;

const LAUNCH: &str = env!("CARGO_BIN_EXE_launch");

/// `systemd-analyze security --threshold=` is on the 0-100 scale of its internal score: 20 is an
/// overall exposure of 2.0 (shown as "OK"; a bare unit scores 9.6 "UNSAFE"). The hal, which needs
/// AF_INET and realtime, is the highest at 1.8.
const EXPOSURE_THRESHOLD: u32 = 20;

fn systemd_analyze() -> Option<PathBuf> {
    let out = Command::new("sh").args(["-c", "command -v systemd-analyze"]).output().ok()?;
    let p = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (out.status.success() && !p.is_empty()).then(|| PathBuf::from(p))
}

fn bin_dir() -> PathBuf {
    Path::new(LAUNCH).parent().unwrap().to_path_buf()
}

/// Generate the stack's units into a fresh directory; returns it and the unit file names.
fn generate(stack: &str, tag: &str) -> (PathBuf, Vec<String>) {
    let dir = std::env::temp_dir().join(format!("hqt_units_{}_{tag}_{stack}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(LAUNCH)
        .args(["systemd", "--stack", stack, "--out", dir.to_str().unwrap(), "--bin-dir", bin_dir().to_str().unwrap()])
        .output()
        .expect("run launch systemd");
    assert!(out.status.success(), "launch systemd --stack {stack}: {}", String::from_utf8_lossy(&out.stderr));
    let mut units: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".service") || n.ends_with(".target"))
        .collect();
    units.sort();
    (dir, units)
}

fn stacks() -> Vec<&'static str> {
    launch::stack::SHIPPED_STACKS.iter().map(|(n, _)| *n).collect()
}

#[test]
fn every_generated_unit_passes_systemd_analyze_verify() {
    let Some(sa) = systemd_analyze() else {
        println!("SKIPPED: systemd-analyze not found (install the `systemd` package to check the units)");
        return;
    };
    for stack in stacks() {
        let (dir, units) = generate(stack, "verify");
        for u in units.iter().filter(|u| u.ends_with(".service")) {
            let text = std::fs::read_to_string(dir.join(u)).unwrap();
            let exec = text.lines().find_map(|l| l.strip_prefix("ExecStart=")).unwrap();
            let bin = exec.split(' ').next().unwrap();
            assert!(Path::new(bin).is_file(), "{stack}/{u}: {bin} missing: build the binaries first (cargo build --workspace --bins)");
        }
        let out = Command::new(&sa).current_dir(&dir).args(["verify", "--recursive-errors=yes", "--man=no"]).args(&units).output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        println!("stack {stack}: systemd-analyze verify --recursive-errors=yes --man=no {} -> {} {}", units.join(" "), out.status, text.trim());
        assert!(out.status.success() && text.trim().is_empty(), "stack {stack}: verify failed:\n{text}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn every_generated_service_is_under_the_exposure_threshold() {
    let Some(sa) = systemd_analyze() else {
        println!("SKIPPED: systemd-analyze not found (install the `systemd` package to check the units)");
        return;
    };
    for stack in stacks() {
        let (dir, units) = generate(stack, "security");
        for u in units.iter().filter(|u| u.ends_with(".service")) {
            let out = Command::new(&sa)
                .current_dir(&dir)
                .args(["security", "--offline=yes", &format!("--threshold={EXPOSURE_THRESHOLD}"), &format!("./{u}")])
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            let overall = text.lines().find(|l| l.contains("Overall exposure level")).unwrap_or("(no overall line)").trim().to_string();
            println!("stack {stack}: {overall}");
            assert!(out.status.success(), "stack {stack}: {u} is over the threshold {EXPOSURE_THRESHOLD} (0-100 scale): {overall}\n{text}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn the_user_and_the_iceoryx2_root_are_created_by_sysusers_and_tmpfiles() {
    let tool = |name: &str| Command::new("sh").args(["-c", &format!("command -v {name}")]).output().ok().filter(|o| o.status.success()).map(|_| name.to_string());
    let (Some(sysusers), Some(tmpfiles)) = (tool("systemd-sysusers"), tool("systemd-tmpfiles")) else {
        println!("SKIPPED: systemd-sysusers / systemd-tmpfiles not found");
        return;
    };
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        println!("SKIPPED: systemd-tmpfiles --root needs root to chown");
        return;
    }
    let (dir, _) = generate("robot", "tmpfiles");
    let root = dir.join("root");
    std::fs::create_dir_all(root.join("etc")).unwrap();
    let run = |exe: &str, file: &str| {
        let o = Command::new(exe).arg(format!("--root={}", root.display())).args(["--create"].iter().filter(|_| exe.ends_with("tmpfiles"))).arg(dir.join(file)).output().unwrap();
        assert!(o.status.success(), "{exe} {file}: {}", String::from_utf8_lossy(&o.stderr));
    };
    run(&sysusers, "sysusers.d/hilqr.conf");
    run(&tmpfiles, "tmpfiles.d/hilqr.conf");
    let passwd = std::fs::read_to_string(root.join("etc/passwd")).unwrap();
    let uid: u32 = passwd.lines().find(|l| l.starts_with("hilqr:")).expect("user hilqr").split(':').nth(2).unwrap().parse().unwrap();
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(root.join("run/hilqr/iox2")).expect("/run/hilqr/iox2 created");
    assert_eq!((m.uid(), m.mode() & 0o777), (uid, 0o700), "iceoryx2 root owned by the stack's user, 0700");
    let _ = std::fs::remove_dir_all(&dir);
}
