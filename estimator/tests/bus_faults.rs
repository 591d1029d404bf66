//! The estimator process survives bus errors in its loop (injected with
//! `HILQR_INJECT_BUS_FAULTS`): while its input cannot be received it publishes predictions flagged
//! `stale input` (so the tracker damps), then fresh estimates again — it never exits, and its exit
//! summary counts the errors.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use process_tests::ChildGuard;

use msgs::{Bus, EstimatedState, HEALTH_STALE_INPUT};

const ESTIMATOR: &str = env!("CARGO_BIN_EXE_estimator");
const FEEDER: &str = env!("CARGO_BIN_EXE_estimator_test_feeder");

#[test]
fn receive_errors_flag_the_output_stale_and_the_estimator_never_exits() {
    let prefix = format!("hqt_estfault_{}", std::process::id());
    // Receive calls 1200..1500 fail (about 300 are spent polling before the input starts): a burst while the input's notifications are pending, then one
    // call per 2 ms prediction once stale — an outage of a few hundred ms.
    let mut est = ChildGuard::adopt(
        Command::new(ESTIMATOR)
            .args(["--prefix", &prefix])
            .env("IOX2_LOG_LEVEL", "Error")
            .env("HILQR_INJECT_BUS_FAULTS", "receive LowState=1200+300")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let bus = Bus::new(&prefix, "estfault_test").unwrap();
    let mut out = bus.subscriber::<EstimatedState>(64).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut feeder = ChildGuard::adopt(Command::new(FEEDER).args(["--prefix", &prefix, "--count", "3000"]).env("IOX2_LOG_LEVEL", "Error").stdout(Stdio::null()).spawn().unwrap());
    let mut phases: Vec<bool> = Vec::new();
    let (mut stale, mut n) = (0, 0);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        let _ = out.wait(Duration::from_millis(10));
        while let Some(s) = out.receive().unwrap() {
            n += 1;
            let st = s.has_health(HEALTH_STALE_INPUT);
            stale += st as u32;
            if phases.last() != Some(&st) {
                phases.push(st);
            }
        }
        if feeder.try_wait().is_some() {
            break;
        }
    }
    assert!(est.try_wait().is_none(), "the estimator exited on an injected bus error");
    assert_eq!(phases, vec![false, true, false], "fresh, stale while receiving fails, fresh again ({stale} stale of {n})");
    assert!(stale >= 10, "{stale} stale predictions");

    est.signal(libc::SIGTERM);
    let o = est.output(Duration::from_secs(10));
    assert!(o.success(), "exit status; stderr:\n{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let summary = stdout.lines().rev().find(|l| l.starts_with("HILQR_SUMMARY")).expect("summary");
    let v: serde_json::Value = serde_json::from_str(summary.trim_start_matches("HILQR_SUMMARY ")).unwrap();
    assert_eq!(v["bus_errors"], 300, "{v}");
}
