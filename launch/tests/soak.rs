//! The short soak CI runs (30 s of the simulated A1 in real time): no file descriptor or
//! shared-memory segment growth after the warm-up, at most [`RSS_GROWTH_KB`] of RSS growth per
//! process, and nothing of the prefix left in /dev/shm once the stack stopped (but the 16-byte
//! `global_mgmt` file iceoryx2 never removes). Lost samples are printed, not asserted: they
//! depend on the machine's load. The 8 h command in the README measures the long-term slope.

use std::process::{Command, Stdio};
use std::time::Duration;

use process_tests::{serial, unique_prefix, ChildGuard};

/// RSS a process may gain after the warm-up (20 % of the soak), kB. Measured 0 for every process
/// (2026-12-24, dev profile) once the stats buffers the loops fill were made resident up front
/// (`msgs::process::resident_with_capacity`); before, filling them page by page gave the bridge
/// +180 kB and the tracker +348 kB in these 24 s. 64 kB leaves room for allocator noise (4-8 kB
/// in a 6 min soak) and fails on one f64 per 1 kHz tick kept for more than 8 s of the 24.
const RSS_GROWTH_KB: f64 = 64.0;

#[test]
fn a_short_soak_has_flat_fds_segments_and_memory_and_leaves_no_segment_behind() {
    let _serial = serial();
    let prefix = unique_prefix("soak");
    let (code, out) = ChildGuard::start(
        Command::new(env!("CARGO_BIN_EXE_launch"))
            .args(["soak", "--minutes", "0.5", "--sample-s", "1", "--no-build", "--json", "--prefix", &prefix])
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    )
    .finish(Duration::from_secs(120));
    for f in std::fs::read_dir("/dev/shm").unwrap().filter_map(|e| e.ok()) {
        if f.file_name().to_string_lossy().starts_with(&format!("{prefix}_")) {
            let _ = std::fs::remove_file(f.path());
        }
    }
    let s: serde_json::Value = out.lines().rev().find_map(|l| serde_json::from_str(l).ok()).expect("soak JSON");
    println!("{s}");
    assert_eq!(s["outcome"], "completed", "{s}");
    assert_eq!(code, Some(0), "{s}");
    assert_eq!(s["shm_segments_left_after_stop"], serde_json::json!([]), "{s}");
    assert_eq!(s["shm_segments_growth"], 0.0, "{s}");
    let procs = s["processes"].as_object().unwrap();
    assert_eq!(procs.len(), 4, "{s}");
    for (name, p) in procs {
        assert!(p["samples"].as_u64().unwrap() >= 20, "{name}: {p}");
        assert_eq!(p["fds_growth"], 0.0, "{name}: file descriptors grow: {p}");
        assert!(p["rss_growth_kb"].as_f64().unwrap() <= RSS_GROWTH_KB, "{name}: RSS grows by more than {RSS_GROWTH_KB} kB after the warm-up: {p}");
    }
}
