//! The tracker process with a plan that starts ahead of the robot (a planner with a real-time
//! lead): the plan it follows goes on until the new plan's start, and the new one takes over
//! there (`tracker::Handover` in the loop); a plan that starts before the robot's time takes
//! over at once.

mod common;

use std::time::Duration;

use common::{stand_plan, T0};
use msgs::process::PeriodicTimer;
use msgs::{Bus, EstimatedState, LowCmd, Trajectory};
use process_tests::{unique_prefix, ChildGuard};
use tracker::{StandConfig, StandPlanner};

const TRACKER: &str = env!("CARGO_BIN_EXE_tracker");
const MS: u64 = 1_000_000;

#[test]
fn a_plan_that_starts_ahead_takes_over_at_its_start_and_a_late_one_at_once() {
    let prefix = unique_prefix("trhand");
    let tracker = ChildGuard::spawn(TRACKER, &["--log-level", "warn", "--prefix", &prefix]);
    let bus = Bus::new(&prefix, "handover_test").unwrap();
    let mut est = bus.publisher::<EstimatedState>().unwrap();
    let mut plans = bus.publisher::<Trajectory>().unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(256).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().canonical().clone();
    // (robot time of the answered estimate, trajectory followed) of every command.
    let mut followed: Vec<(u64, u64)> = Vec::new();
    // Built before the 1 kHz feed: a pause in the estimates longer than the tracker's estimator
    // timeout would make it damp.
    let (p1, p2, p3) = (stand_plan(1, T0, 50), stand_plan(2, T0 + 150 * MS, 50), stand_plan(3, T0 + 190 * MS, 50));
    let mut timer = PeriodicTimer::new(1_000_000);
    for i in 0..300u64 {
        timer.wait();
        match i {
            // Plan 1 covers 0-500 ms.
            0 => plans.publish(&p1).map(drop).unwrap(),
            // At 100 ms, plan 2 for 150 ms: ahead of the robot, plan 1 still covers it.
            100 => plans.publish(&p2).map(drop).unwrap(),
            // At 200 ms, plan 3 from 190 ms: its start has passed, it takes over at once.
            200 => plans.publish(&p3).map(drop).unwrap(),
            _ => {}
        }
        est.publish_with(|e| {
            e.set_from_qv(&stand.q, &[0.0; 18]);
            e.contact_mask = 0b1111;
            e.contact_probability = [1.0; 4];
            e.robot_time_ns = T0 + i * MS;
        })
        .unwrap();
        while let Some(c) = cmds.receive().unwrap() {
            // A damping tick (a gap in this feed longer than the estimator timeout) says nothing
            // about which plan is followed; a fall back to standing (id 0, stand gains) does.
            if !c.motors.iter().all(|m| m.kp == 0.0 && m.tau == 0.0) {
                followed.push((c.robot_time_ns, c.trajectory_id));
            }
        }
    }
    drop(tracker);
    let mut changes: Vec<(u64, u64)> = Vec::new();
    for &(t, id) in &followed {
        if changes.last().is_none_or(|&(_, last)| last != id) {
            changes.push((t.saturating_sub(T0) / MS, id));
        }
    }
    eprintln!("(ms, plan) where the followed plan changed: {changes:?}");
    let ids = |from_ms: u64, to_ms: u64| -> Vec<u64> {
        let mut v: Vec<u64> = followed.iter().filter(|(t, _)| (T0 + from_ms * MS..T0 + to_ms * MS).contains(t)).map(|&(_, id)| id).collect();
        v.dedup();
        v
    };
    // A few ticks of slack after each publication: the plan reaches the tracker with the next estimates.
    assert_eq!(ids(20, 100), vec![1], "plan 1 is followed");
    assert_eq!(ids(105, 150), vec![1], "plan 2 does not interrupt plan 1 before its start");
    // Up to 199 ms: plan 3 arrives after the estimate of 199 ms, and the tracker re-answers its
    // last estimate when a plan arrives (a0618c1), so 199 ms may be answered by plan 3 as well.
    assert_eq!(ids(150, 199), vec![2], "plan 2 takes over at its start");
    assert_eq!(ids(205, 300), vec![3], "a plan whose start has passed takes over at once");
}
