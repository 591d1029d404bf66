//! The estimator as a real process: NaN inputs are rejected and counted (never reach the output),
//! a 100 ms gap in LowState yields predictions flagged `stale input`, and the flag clears when
//! input returns.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use msgs::{Bus, EstimatedState, LoopStats, HEALTH_STALE_INPUT};
use process_tests::ChildGuard;

const ESTIMATOR: &str = env!("CARGO_BIN_EXE_estimator");
const FEEDER: &str = env!("CARGO_BIN_EXE_estimator_test_feeder");

#[test]
fn nan_samples_are_rejected_and_a_gap_is_flagged_stale_then_recovers() {
    let prefix = format!("hqt_est_{}", std::process::id());
    let _est = ChildGuard::start(Command::new(ESTIMATOR).args(["--prefix", &prefix]).stdout(Stdio::null()));
    let bus = Bus::new(&prefix, "est_test").unwrap();
    let mut out = bus.subscriber::<EstimatedState>(64).unwrap();
    let mut stats = bus.subscriber::<LoopStats>(64).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let feeder = ChildGuard::spawn(FEEDER, &["--prefix", &prefix, "--count", "1500", "--nan-every", "50", "--gap-after", "700", "--gap-ms", "100"]);
    let (mut phases, mut n, mut stale_seen, mut fresh_after_stale) = (Vec::new(), 0u64, 0u64, 0u64);
    let mut invalid_reported = 0;
    let mut heights = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(8) {
        let _ = out.wait(Duration::from_millis(10));
        while let Some(s) = out.receive().unwrap() {
            n += 1;
            let stale = s.has_health(HEALTH_STALE_INPUT);
            if stale {
                stale_seen += 1;
            } else if stale_seen > 0 {
                fresh_after_stale += 1;
            }
            if phases.last() != Some(&stale) {
                phases.push(stale);
            }
            heights.push(s.base_position[2]);
        }
        while let Some(l) = stats.receive().unwrap() {
            if l.process_name() == "estimator" {
                invalid_reported += l.invalid_inputs;
            }
        }
        if fresh_after_stale > 300 {
            break;
        }
    }
    let (_, fo) = feeder.finish(Duration::from_secs(30));
    let sent: serde_json::Value = serde_json::from_str(fo.lines().last().unwrap()).unwrap();
    // Wait for one more LoopStats window so the last rejections are reported.
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(1500) {
        let _ = stats.wait(Duration::from_millis(100));
        while let Some(l) = stats.receive().unwrap() {
            if l.process_name() == "estimator" {
                invalid_reported += l.invalid_inputs;
            }
        }
    }
    assert_eq!(out.stats().invalid, 0, "no invalid estimate may be published");
    assert_eq!(invalid_reported, sent["nans"].as_u64().unwrap(), "every NaN input counted in LoopStats");
    assert!(n > 900, "estimates published: {n}");
    assert_eq!(phases, vec![false, true, false], "fresh, then stale during the gap, then fresh again");
    assert!(stale_seen >= 20 && stale_seen <= 60, "~2 ms predictions over ~80 ms of staleness: {stale_seen}");
    // The standing robot's height is estimated near the stand pose's (about 0.26-0.30 m).
    let h = heights[heights.len() - 1];
    assert!(h > 0.2 && h < 0.35, "height {h}");
}
