//! systemd's notify protocol, without systemd: the test binds the `NOTIFY_SOCKET` (a Unix datagram
//! socket) and starts `demo_listener` (which uses `msgs::process::SystemdNotify` as every stack
//! process is meant to) with `WATCHDOG_USEC`, feeding it `LowState` at 1 kHz.
//! - READY arrives first, and only once the port is open: a burst published right after READY
//!   is received from its first sample, none lost.
//! - WATCHDOG=1 arrives at WATCHDOG_USEC/4 while the loop beats, never a gap near the interval.
//! - Once the loop stalls (`--stall-after-ms`; the process stays alive, its helper thread too),
//!   no WATCHDOG arrives, and STATUS says why; STOPPING=1 on SIGTERM.

use std::os::unix::net::UnixDatagram;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use msgs::{Bus, LowState, StateSource};
use process_tests::{serial, unique_prefix, ChildGuard};

const LISTENER: &str = env!("CARGO_BIN_EXE_demo_listener");
const WATCHDOG_USEC: u64 = 200_000;
const STALL_AFTER_MS: u64 = 1000;

fn publish(p: &mut msgs::TopicPublisher<LowState>, i: u64) {
    p.publish_with(|s| {
        s.robot_time_ns = i * 1_000_000;
        s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
        s.imu.accelerometer = [0.0, 0.0, 9.81];
        s.source = StateSource::Simulation as u8;
        for (k, m) in s.motors.iter_mut().enumerate() {
            m.q = robot::STAND_POSE[k];
        }
    })
    .expect("publish LowState");
}

#[test]
fn ready_after_the_ports_watchdog_at_the_cadence_and_none_once_the_loop_stalls() {
    let _serial = serial();
    let prefix = unique_prefix("sdnotify");
    let sock_path = std::env::temp_dir().join(format!("{prefix}.notify"));
    let _ = std::fs::remove_file(&sock_path);
    let sock = UnixDatagram::bind(&sock_path).expect("bind the fake NOTIFY_SOCKET");
    sock.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
    let (tx, rx) = mpsc::channel::<(Instant, String)>();
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let reader_done = done.clone();
    let reader = std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        let end = Instant::now() + Duration::from_secs(30);
        while Instant::now() < end && !reader_done.load(std::sync::atomic::Ordering::SeqCst) {
            if let Ok(n) = sock.recv(&mut buf) {
                if tx.send((Instant::now(), String::from_utf8_lossy(&buf[..n]).into_owned())).is_err() {
                    return;
                }
            }
        }
    });

    let bus = Bus::new(&prefix, "test_talker").unwrap();
    let mut talker = bus.publisher::<LowState>().unwrap();
    let first_published = talker.next_seq();
    let child = ChildGuard::start(
        Command::new(LISTENER)
            .args(["--prefix", &prefix, "--stall-after-ms", &STALL_AFTER_MS.to_string()])
            .env("NOTIFY_SOCKET", &sock_path)
            .env("WATCHDOG_USEC", WATCHDOG_USEC.to_string())
            .stdout(Stdio::piped()),
    );
    let mut msgs: Vec<(Instant, String)> = Vec::new();
    let (t_ready, first) = loop {
        let m = rx.recv_timeout(Duration::from_secs(15)).expect("no READY=1 within 15 s");
        msgs.push(m.clone());
        if m.1.lines().any(|l| l == "READY=1") {
            break (m.0, msgs.len() == 1);
        }
    };
    assert!(first, "READY must be the first message: {msgs:?}");
    // A burst right after READY (faster than any port set-up), then 1 kHz until the end.
    let mut i = 0;
    for _ in 0..5 {
        publish(&mut talker, i);
        i += 1;
    }
    let end = t_ready + Duration::from_millis(STALL_AFTER_MS + 1000);
    while Instant::now() < end {
        publish(&mut talker, i);
        i += 1;
        std::thread::sleep(Duration::from_millis(1));
        while let Ok(m) = rx.try_recv() {
            msgs.push(m);
        }
    }
    child.signal(libc::SIGTERM);
    std::thread::sleep(Duration::from_millis(300));
    while let Ok(m) = rx.try_recv() {
        msgs.push(m);
    }
    let (code, out) = child.finish(Duration::from_secs(10));
    done.store(true, std::sync::atomic::Ordering::SeqCst);
    let _ = reader.join();
    let _ = std::fs::remove_file(&sock_path);

    let since = |t: Instant| t.saturating_duration_since(t_ready).as_secs_f64() * 1e3;
    let watchdogs: Vec<f64> = msgs.iter().filter(|(_, m)| m.lines().any(|l| l == "WATCHDOG=1")).map(|(t, _)| since(*t)).collect();
    // Healthy phase: from 100 ms after READY to 100 ms before the stall.
    let healthy: Vec<f64> = watchdogs.iter().copied().filter(|&t| t > 100.0 && t < (STALL_AFTER_MS - 100) as f64).collect();
    let mut gaps: Vec<f64> = healthy.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let cadence_ms = (WATCHDOG_USEC / 4) as f64 / 1e3;
    let median = gaps.get(gaps.len() / 2).copied().unwrap_or(f64::NAN);
    let max_gap = gaps.last().copied().unwrap_or(f64::NAN);
    // Stalled phase: from one check period (plus scheduling slack) after the stall to SIGTERM.
    let stalled: Vec<f64> = watchdogs.iter().copied().filter(|&t| t > (STALL_AFTER_MS as f64 + cadence_ms + 150.0)).collect();
    let summary: serde_json::Value = out.lines().find_map(|l| l.strip_prefix("HILQR_SUMMARY ")).map(|j| serde_json::from_str(j).unwrap()).expect("listener summary");
    println!(
        "{}",
        serde_json::json!({"watchdog_usec": WATCHDOG_USEC, "cadence_expected_ms": cadence_ms, "healthy_watchdogs": healthy.len(), "gap_median_ms": median,
            "gap_max_ms": max_gap, "watchdogs_while_stalled": stalled.len(), "listener": summary})
    );

    assert_eq!(code, Some(0), "listener exit");
    assert_eq!(summary["first_seq"].as_u64(), Some(first_published), "the first sample published right after READY was missed: READY came before the port was open ({summary})");
    assert_eq!(summary["lost"], 0, "{summary}");
    assert!(healthy.len() >= 10, "too few WATCHDOG=1 while the loop beat: {watchdogs:?}");
    assert!((0.6 * cadence_ms..1.6 * cadence_ms).contains(&median), "WATCHDOG cadence {median:.1} ms, expected {cadence_ms} ms: {gaps:?}");
    assert!(max_gap < 0.75 * (WATCHDOG_USEC as f64 / 1e3), "a keep-alive gap of {max_gap:.1} ms comes near the {} ms watchdog: {gaps:?}", WATCHDOG_USEC / 1000);
    assert!(stalled.is_empty(), "WATCHDOG=1 kept coming after the loop stalled at {STALL_AFTER_MS} ms: {stalled:?}");
    assert!(msgs.iter().any(|(t, m)| since(*t) > STALL_AFTER_MS as f64 && m.contains("STATUS=control loop stalled")), "no STATUS about the stall: {msgs:?}");
    assert!(msgs.iter().any(|(_, m)| m.lines().any(|l| l == "STOPPING=1")), "no STOPPING=1 on SIGTERM");
}
