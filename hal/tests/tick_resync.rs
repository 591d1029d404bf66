//! The real `hal` binary through tick discontinuities from the fake robot: an MCU tick reset
//! (the tick goes back by ~1000 s) and one valid-CRC datagram with a tick 20 minutes ahead. In
//! both cases states keep being published within a few cycles, robot time never goes back, the
//! far-ahead tick never reaches the bus, and the commands keep being forwarded (no damping from
//! a state timeout).

mod common;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::*;
use hal::fake_robot::FakeRobot;
use hal::mapping::RESYNC_AFTER;
use hal::safety::CommandKind;
use msgs::{Bus, LowState};

/// Receive LowStates for `d`, recording (arrival, robot_time_ns).
fn pump(sub: &mut msgs::TopicSubscriber<LowState>, d: Duration, seen: &mut Vec<(Instant, u64)>) {
    let end = Instant::now() + d;
    while Instant::now() < end {
        while let Ok(Some(s)) = sub.receive() {
            seen.push((Instant::now(), s.robot_time_ns));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn exit_counters(lines: &[String]) -> serde_json::Value {
    let last = lines.iter().rev().find(|l| l.contains("hal_exit")).expect("exit summary line");
    serde_json::from_str::<serde_json::Value>(last).expect("JSON")["counters"].clone()
}

#[test]
fn states_resume_after_an_mcu_tick_reset_and_ignore_one_tick_far_ahead() {
    let _serial = serial();
    let prefix = Prefix::new();
    // The MCU has been up for ~1000 s.
    let robot = FakeRobot::start(1_000_000_000, true).unwrap();
    let bus = Bus::new(&prefix.0, "test").unwrap();
    let mut states = bus.subscriber::<LowState>(256).unwrap();
    let _commander = start_commander(&prefix);
    let mut hal = start_hal(&prefix, &robot, &[]);
    let t0 = Instant::now();
    assert!(wait_kind(&robot, CommandKind::Active, t0, Duration::from_secs(5)).is_some(), "no forwarding; stderr:\n{}", hal.stderr_text());
    let mut seen = Vec::new();
    pump(&mut states, Duration::from_millis(300), &mut seen);
    assert!(seen.len() > 150, "{} states before the reset", seen.len());

    // 1. The MCU resets: its tick restarts near 0, i.e. ~1000 s back.
    let t_reset = Instant::now();
    robot.shared().tick_offset.store(0u32.wrapping_sub(1_000_000_000), Ordering::SeqCst);
    let n_before = seen.len();
    pump(&mut states, Duration::from_millis(400), &mut seen);
    let after: Vec<_> = seen[n_before..].to_vec();
    assert!(after.len() > 200, "only {} states in the 400 ms after a tick reset; stderr:\n{}", after.len(), hal.stderr_text());
    let first = after[0].0 - t_reset;
    assert!(first < Duration::from_millis(100), "first state {first:?} after the reset (resync after {RESYNC_AFTER} ticks)");
    assert!(seen.windows(2).all(|w| w[1].1 > w[0].1), "robot time went back across the reset");
    // No damping: the states came back long before the 50 ms state timeout could trip, or at
    // worst shortly after; the commands are forwarded again at the end.
    assert!(wait_kind(&robot, CommandKind::Active, Instant::now(), Duration::from_millis(500)).is_some(), "not forwarding after the reset");

    // 2. One datagram with a tick 20 minutes ahead.
    let n_before = seen.len();
    robot.shared().tick_jump_once.store(1_200_000_000, Ordering::SeqCst);
    pump(&mut states, Duration::from_millis(400), &mut seen);
    let after: Vec<_> = seen[n_before..].to_vec();
    assert!(after.len() > 200, "only {} states in the 400 ms after a far-ahead tick; stderr:\n{}", after.len(), hal.stderr_text());
    let steps_ms: Vec<f64> = seen[n_before - 1..].windows(2).map(|w| (w[1].1 - w[0].1) as f64 * 1e-6).collect();
    let max_step = steps_ms.iter().cloned().fold(0.0, f64::max);
    assert!(max_step < 100.0, "robot time jumped by {max_step} ms: the far-ahead tick was published");
    assert!(seen.windows(2).all(|w| w[1].1 > w[0].1), "robot time not increasing");

    hal.terminate();
    let (ok, lines) = hal.wait_exit(Duration::from_secs(5));
    assert!(ok, "hal exit status; stderr:\n{}", hal.stderr_text());
    let c = exit_counters(&lines);
    assert_eq!(c["tick_resyncs"], 1, "one resync (the reset), none for the single far-ahead tick: {c}");
    assert!(hal.stderr_text().contains("resynchronised"), "no log line for the resync; stderr:\n{}", hal.stderr_text());
}
