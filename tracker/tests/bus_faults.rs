//! The tracker process survives bus errors in its loop (injected with `HILQR_INJECT_BUS_FAULTS`):
//! while its operator channel cannot be read it damps (it could miss an e-stop), while its
//! estimate cannot be received it damps after the estimator timeout, and afterwards it stands
//! again — it never exits. Its exit summary counts the errors.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use process_tests::ChildGuard;

use msgs::process::PeriodicTimer;
use msgs::{Bus, EstimatedState, LowCmd};

const TRACKER: &str = env!("CARGO_BIN_EXE_tracker");

/// (tick index, damping?) of every LowCmd received while feeding `n` standing estimates at 1 kHz.
fn feed_and_watch(prefix: &str, n: u64) -> Vec<(u64, bool)> {
    let bus = Bus::new(prefix, "busfault_test").unwrap();
    let mut est = bus.publisher::<EstimatedState>().unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(64).unwrap();
    let mut q = [0.0; 19];
    q[2] = 0.28;
    q[6] = 1.0;
    q[7..].copy_from_slice(&robot::STAND_POSE);
    let mut seen = Vec::new();
    let mut timer = PeriodicTimer::new(1_000_000);
    for i in 0..n {
        timer.wait();
        est.publish_with(|e| {
            e.set_from_qv(&q, &[0.0; 18]);
            e.contact_mask = 0b1111;
            e.contact_probability = [1.0; 4];
            e.robot_time_ns = 1_000_000_000 + i * 1_000_000;
        })
        .unwrap();
        while let Some(c) = cmds.receive().unwrap() {
            let damping = c.motors.iter().all(|m| m.kp == 0.0 && m.tau == 0.0);
            seen.push((i, damping));
        }
    }
    seen
}

#[test]
fn operator_channel_errors_damp_estimate_errors_damp_and_the_tracker_never_exits() {
    let prefix = format!("hqt_trkfault_{}", std::process::id());
    // Calls of receive OperatorCommand 1500..2000 and of receive EstimatedState 3000..3300 fail
    // (about one call per tick each once estimates flow).
    let mut trk = ChildGuard::adopt(
        Command::new(TRACKER)
            .args(["--prefix", &prefix])
            .env("IOX2_LOG_LEVEL", "Error")
            .env("HILQR_INJECT_BUS_FAULTS", "receive OperatorCommand=1500+500,receive EstimatedState=3000+300")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // The tracker builds its stand reference first; wait until it answers.
    let start = Instant::now();
    let seen = loop {
        let s = feed_and_watch(&prefix, 200);
        if !s.is_empty() || start.elapsed() > Duration::from_secs(30) {
            break s;
        }
    };
    assert!(!seen.is_empty(), "tracker never answered");
    let seen = feed_and_watch(&prefix, 5000);
    assert!(trk.try_wait().is_none(), "the tracker exited on an injected bus error");
    let damped = |from: u64, to: u64| seen.iter().filter(|s| s.0 >= from && s.0 < to).map(|s| s.1).collect::<Vec<_>>();
    // Ticks are counted from the tracker's first call; allow a few hundred ticks of slack either way.
    let before = damped(0, 1000);
    assert!(before.len() > 500 && before.iter().filter(|d| !**d).count() > before.len() * 9 / 10, "standing before the faults");
    let op_fault: Vec<u64> = seen.iter().filter(|s| s.1).map(|s| s.0).collect();
    assert!(op_fault.len() >= 400, "only {} damping commands while the operator channel failed", op_fault.len());
    let tail = damped(4500, 5000);
    assert!(tail.len() > 300 && tail.iter().all(|d| !d), "standing again after the faults");

    // SIGTERM: a clean exit whose summary counts the 800 errors.
    trk.signal(libc::SIGTERM);
    let o = trk.output(Duration::from_secs(10));
    assert!(o.success(), "exit status; stderr:\n{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let summary = stdout.lines().rev().find(|l| l.starts_with("HILQR_SUMMARY")).expect("summary");
    let v: serde_json::Value = serde_json::from_str(summary.trim_start_matches("HILQR_SUMMARY ")).unwrap();
    assert_eq!(v["bus_errors"], 800, "{v}");
    assert!(v["compute_p99_us"].as_f64().unwrap() > 0.0 && v.get("tick_p99_us").is_none(), "compute time is reported as compute_*: {v}");
}
