//! One real trial through `launch`: Instant QP (the cheapest controller) walking 3 s with a
//! 0.5 m/s lateral push at 1.201 s, lock-step, in the dev profile. Checks the JSON row, the
//! trial's files, the gait-clock offset the push times rely on, and that a second invocation
//! resumes (runs nothing, reports the same row).
//!
//! Needs the stack's binaries next to the test's `experiments` binary (CI builds them first:
//! `cargo build --workspace --bins`). About 40 s of wall time on 2 cores.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_experiments")).parent().unwrap().to_path_buf()
}

fn run(out: &Path) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_experiments"))
        .args(["table2", "--controllers", "instant_qp", "--pushes", "0.5", "--push-times", "1.201", "--duration", "3", "--no-build", "--json", "--out"])
        .arg(out)
        .output()
        .expect("experiments runs");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "experiments failed: {}\n{stdout}\n{}", o.status, String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap_or_else(|e| panic!("{e}: {stdout}"))
}

#[test]
fn one_real_instant_qp_trial_gives_its_row_and_resumes() {
    for b in ["launch", "record", "sim_bridge", "estimator", "tracker", "instant_qp"] {
        assert!(bin_dir().join(b).is_file(), "{} is missing: build the binaries first (cargo build --workspace --bins)", bin_dir().join(b).display());
    }
    let out = std::env::temp_dir().join(format!("exp_one_trial_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let v = run(&out);
    assert_eq!((v["table"].as_str(), v["planned"].as_u64(), v["finished"].as_u64(), v["ran"].as_u64()), (Some("table2"), Some(1), Some(1), Some(1)), "{v}");
    let t = &v["trials"][0];
    assert_eq!(
        (t["controller"].as_str(), t["push_mps"].as_f64(), t["push_at_s"].as_f64(), t["seed"].as_u64()),
        (Some("instant_qp"), Some(0.5), Some(1.201), Some(4))
    );
    assert!(t["fell"].is_boolean(), "{t}");
    // The push is real (the base moved sideways) and the robot kept stepping after it.
    let dev = t["max_lateral_dev_m"].as_f64().unwrap();
    assert!(dev > 0.02 && dev < 2.0, "{t}");
    assert!(t["contact_changes_after_push"].as_u64().unwrap() > 4, "{t}");
    assert!(t["body_hit_ground"].is_null() || t["body_hit_ground"].is_boolean(), "{t}");
    let cell = &v["cells"][0];
    assert_eq!((cell["controller"].as_str(), cell["trials"].as_u64(), cell["planned"].as_u64()), (Some("instant_qp"), Some(1), Some(1)), "{cell}");

    // The trial directory: the scenario it ran, the recording, the trace, the plots.
    let dir = PathBuf::from(t["dir"].as_str().unwrap());
    let scenario: toml::Table = toml::from_str(&std::fs::read_to_string(dir.join("trial_scenario.toml")).unwrap()).unwrap();
    assert_eq!((scenario["duration-s"].as_float(), scenario["seed"].as_integer()), (Some(3.0), Some(4)));
    assert_eq!(scenario["push"][0]["time-s"].as_float(), Some(1.201));
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    assert!(trace.lines().count() > 250, "3 s at 100 Hz");
    assert!(out.join("plots/lateral_0p5.svg").is_file());

    // The push times assume the gait clock starts at robot time 1 ms (the first estimate):
    // the first plan of the run answers the state at 0.001 s.
    let csv = dir.join("csv_check");
    let st = Command::new(bin_dir().join("record")).arg("export").arg(dir.join("run.mcap")).arg("--out").arg(&csv).output().unwrap();
    assert!(st.status.success());
    let traj = std::fs::read_to_string(csv.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = traj.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "t0_robot_s").unwrap();
    let t0: f64 = traj.lines().nth(1).unwrap().split(',').nth(col).unwrap().parse().unwrap();
    assert!((t0 - experiments::push_times::GAIT_CLOCK_OFFSET_S).abs() < 1e-9, "first plan at {t0} s");

    // Again: nothing runs, the same row is reported.
    let again = run(&out);
    assert_eq!((again["ran"].as_u64(), again["skipped"].as_u64(), again["finished"].as_u64()), (Some(0), Some(1), Some(1)), "{again}");
    assert_eq!(again["trials"][0], v["trials"][0]);
    std::fs::remove_dir_all(&out).unwrap();
}
