//! The estimator process through robot-time discontinuities: a sample 10^18 ns in the future
//! (which an unbounded gap integration would take days on) and a clock reset back to 1 s. It
//! keeps publishing, flags the estimates after each jump `time reset` for a while, counts both
//! jumps in its exit summary, and the estimate stays finite and standing.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use process_tests::ChildGuard;

use msgs::{Bus, EstimatedState, HEALTH_TIME_RESET};

const ESTIMATOR: &str = env!("CARGO_BIN_EXE_estimator");
const FEEDER: &str = env!("CARGO_BIN_EXE_estimator_test_feeder");

const FAR_NS: u64 = 1_000_000_000_000_000_000;

#[test]
fn a_far_future_sample_and_a_clock_reset_are_survived_flagged_and_counted() {
    let prefix = format!("hqt_estjump_{}", std::process::id());
    let est = ChildGuard::adopt(Command::new(ESTIMATOR).args(["--prefix", &prefix]).env("IOX2_LOG_LEVEL", "Error").stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap());
    let bus = Bus::new(&prefix, "estjump_test").unwrap();
    let mut out = bus.subscriber::<EstimatedState>(64).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let far = format!("400:{FAR_NS}");
    let feeder = Command::new(FEEDER)
        .args(["--prefix", &prefix, "--count", "1200", "--jump", &far, "--jump", "800:1000000000"])
        .env("IOX2_LOG_LEVEL", "Error")
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut feeder = ChildGuard::adopt(feeder);
    // (robot time, flagged) of every estimate.
    let mut seen: Vec<(u64, bool, f64)> = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        let _ = out.wait(Duration::from_millis(10));
        while let Some(s) = out.receive().unwrap() {
            seen.push((s.robot_time_ns, s.has_health(HEALTH_TIME_RESET), s.base_position[2]));
        }
        if feeder.try_wait().is_some() && start.elapsed() > Duration::from_millis(200) {
            std::thread::sleep(Duration::from_millis(100));
            while let Some(s) = out.receive().unwrap() {
                seen.push((s.robot_time_ns, s.has_health(HEALTH_TIME_RESET), s.base_position[2]));
            }
            break;
        }
    }
    // Estimates on all three clocks: before the jump, far ahead, and after the reset.
    let first_ahead = seen.iter().position(|s| s.0 >= FAR_NS).expect("no estimate after the far-future sample (the estimator hung?)");
    let last_ahead = seen.iter().rposition(|s| s.0 >= FAR_NS).unwrap();
    let before = first_ahead;
    let ahead = last_ahead + 1 - first_ahead;
    let after_reset: Vec<_> = seen[last_ahead + 1..].iter().collect();
    assert!(before > 300, "estimates before the jump: {before}");
    assert!(ahead > 300, "estimates after the far-future sample: {ahead}");
    assert!(after_reset.len() > 300, "estimates after the clock reset: {}", after_reset.len());
    assert!(after_reset.iter().all(|s| s.0 >= 1_000_000_000 && s.0 < 2_000_000_000), "after the reset, robot time restarts at 1 s");
    // The first estimates after each jump are flagged, the last ones no longer.
    assert!(seen[first_ahead].1, "the estimate at the far-future sample is not flagged");
    assert!(seen[first_ahead + 20].1, "flag held for a while");
    assert!(after_reset[0].1 && after_reset[20].1, "estimates after the clock reset are not flagged");
    assert!(!after_reset.last().unwrap().1, "flag cleared once the filter has run 100 ms on the new clock");
    assert!(!seen[first_ahead - 1].1);
    let h = after_reset.last().unwrap().2;
    assert!(h > 0.2 && h < 0.35, "height after the jumps {h}");

    // SIGTERM: the exit summary counts both jumps.
    est.signal(libc::SIGTERM);
    let o = est.output(Duration::from_secs(10));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let summary = stdout.lines().rev().find(|l| l.starts_with("HILQR_SUMMARY")).unwrap_or_else(|| panic!("no summary; stderr:\n{}", String::from_utf8_lossy(&o.stderr)));
    let v: serde_json::Value = serde_json::from_str(summary.trim_start_matches("HILQR_SUMMARY ")).unwrap();
    assert_eq!(v["time_resets"], 2, "{v}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("robot time jumped: filter reset"), "no log line; stderr:\n{stderr}");
}
