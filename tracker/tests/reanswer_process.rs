//! The tracker process re-answers its last state as soon as a new plan arrives, not at its wait's
//! timeout. The lock-step gate holds the simulation until a plan that answers the state has been
//! applied; a tracker that noticed the plan only when its 10 ms wait on the estimate timed out
//! made every gated tick of a baseline run 10 ms long (a 10 s walk took 100 s, at 22 % CPU).

mod common;

use std::time::{Duration, Instant};

use common::{stand_plan, T0};
use msgs::{Bus, EstimatedState, LowCmd, Trajectory};
use process_tests::{unique_prefix, ChildGuard};
use tracker::{StandConfig, StandPlanner};

const TRACKER: &str = env!("CARGO_BIN_EXE_tracker");
const MS: u64 = 1_000_000;

#[test]
fn a_plan_that_arrives_after_its_state_was_answered_is_applied_at_once() {
    let prefix = unique_prefix("trreans");
    let tracker = ChildGuard::spawn(TRACKER, &["--log-level", "warn", "--prefix", &prefix]);
    let bus = Bus::new(&prefix, "reanswer_test").unwrap();
    let mut est = bus.publisher::<EstimatedState>().unwrap();
    let mut plans = bus.publisher::<Trajectory>().unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(256).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().canonical().clone();
    const ROUNDS: u64 = 20;
    let built: Vec<Box<Trajectory>> = (0..ROUNDS).map(|r| stand_plan(r + 1, T0 + r * 20 * MS, 20)).collect();
    let mut delays_ms = Vec::new();
    for (r, plan) in built.iter().enumerate() {
        let t = T0 + r as u64 * 20 * MS;
        est.publish_with(|e| {
            e.set_from_qv(&stand.q, &[0.0; 18]);
            e.contact_mask = 0b1111;
            e.contact_probability = [1.0; 4];
            e.robot_time_ns = t;
        })
        .unwrap();
        // The answer from the old plan (or the stand reference), then the new plan 2 ms later.
        let deadline = Instant::now() + Duration::from_millis(500);
        while Instant::now() < deadline && !std::iter::from_fn(|| cmds.receive().unwrap()).any(|c| c.robot_time_ns == t) {
            std::thread::sleep(Duration::from_micros(100));
        }
        std::thread::sleep(Duration::from_millis(2));
        plans.publish(plan).map(drop).unwrap();
        let sent = Instant::now();
        let deadline = sent + Duration::from_millis(500);
        let mut answered = None;
        while answered.is_none() && Instant::now() < deadline {
            while let Some(c) = cmds.receive().unwrap() {
                if c.robot_time_ns == t && c.trajectory_id == plan.trajectory_id {
                    answered = Some(sent.elapsed());
                }
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        let a = answered.unwrap_or_else(|| panic!("round {r}: the plan was never applied to the state it answers"));
        delays_ms.push(a.as_secs_f64() * 1e3);
    }
    drop(tracker);
    delays_ms.sort_by(f64::total_cmp);
    let median = delays_ms[delays_ms.len() / 2];
    eprintln!("plan published → state re-answered, ms (sorted): {delays_ms:.2?}");
    // Woken by the plan: 0.17-0.19 ms here; woken by the 10 ms wait on the estimate (before
    // msgs::wait_any): 10.9-17.4 ms, median 13.3. 4 ms sits between, with room for a loaded
    // machine (the median of 20 rounds, not a single one).
    assert!(median < 4.0, "median re-answer delay {median:.2} ms: the tracker waits for its timeout, not for the plan");
}
