//! The planner as a process among real neighbours: the lock-step gate holds the simulation while
//! the planner solves (and nothing damps meanwhile); a killed planner leaves the robot standing
//! on the tracker and a restarted one is followed again without restarting anyone else; stale
//! and invalid estimates stop the plans; in real time with a lead, a warm plan starts the lead
//! after its estimate and an estimate before the last plan's start starts no solve.
//!
//! The planner runs a small problem here (20 knots, one iteration per gate, 4 step sizes): these
//! tests are about the process, not about catching pushes (the main job and `launch`'s test).

use std::time::{Duration, Instant};

use msgs::{Bus, EstimatedState, LowCmd, LowState, Trajectory, HEALTH_STALE_INPUT};
use process_tests::{serial, summary_json, temp_file, unique_prefix, workspace_bin, ChildGuard};

const SMALL: &str = "horizon = 20\nlock-step-iterations = 1\nstep-sizes = 4\n";

fn planner(prefix: &str, clock: &str) -> ChildGuard {
    let cfg = temp_file("planner_small.toml", SMALL).display().to_string();
    ChildGuard::spawn(&workspace_bin("planner"), &["--log-level", "warn", "--prefix", prefix, "--clock", clock, "--config", &cfg])
}

struct Stack {
    estimator: ChildGuard,
    tracker: ChildGuard,
    sim: ChildGuard,
}

/// The gated lock-step stack of the main job around an already running planner.
fn start(prefix: &str, tag: &str, duration_s: f64, gate_timeout_ms: u32) -> Stack {
    let quiet = ["--log-level", "warn", "--prefix", prefix];
    let mut a = quiet.to_vec();
    a.extend(["--stale-timeout-ms", "5000"]);
    let estimator = ChildGuard::spawn(&workspace_bin("estimator"), &a);
    let mut a = quiet.to_vec();
    a.extend(["--estimator-timeout-ms", "5000"]);
    let tracker = ChildGuard::spawn(&workspace_bin("tracker"), &a);
    std::thread::sleep(Duration::from_millis(1500));
    let sc = temp_file(&format!("{tag}.toml"), &format!("name = \"{tag}\"\nduration-s = {duration_s}\nseed = 5\n")).display().to_string();
    let gate_timeout = gate_timeout_ms.to_string();
    let mut a = quiet.to_vec();
    a.extend(["--clock", "lock-step", "--scenario", &sc, "--wait-for-trajectory", "--gate-ms", "10"]);
    let cfg = temp_file(&format!("{tag}_bridge.toml"), &format!("gate-timeout-ms = {gate_timeout}\n")).display().to_string();
    a.extend(["--config", &cfg]);
    let sim = ChildGuard::spawn(&workspace_bin("sim_bridge"), &a);
    Stack { estimator, tracker, sim }
}

fn finish(s: Stack, timeout: Duration) -> (serde_json::Value, serde_json::Value) {
    let (code, out) = s.sim.finish(timeout);
    summaries(s.estimator, s.tracker, code, out)
}

/// Stops the simulation before its scenario ends (SIGINT: it still reports).
fn interrupt(s: Stack) -> (serde_json::Value, serde_json::Value) {
    let (code, out) = s.sim.stop(libc::SIGINT, Duration::from_secs(10));
    summaries(s.estimator, s.tracker, code, out)
}

fn summaries(estimator: ChildGuard, tracker: ChildGuard, code: Option<i32>, out: String) -> (serde_json::Value, serde_json::Value) {
    assert_eq!(code, Some(0), "sim_bridge did not finish:\n{out}");
    let bridge = summary_json(&out);
    drop(estimator);
    let (_, tout) = tracker.stop(libc::SIGINT, Duration::from_secs(10));
    (bridge, summary_json(&tout))
}

/// Newest LowState robot time seen so far (ns).
fn newest(sub: &mut msgs::TopicSubscriber<LowState>, last: &mut u64) -> u64 {
    while let Ok(Some(s)) = sub.receive() {
        *last = (*last).max(s.robot_time_ns);
    }
    *last
}

#[test]
fn the_gate_holds_the_simulation_while_the_planner_is_stopped_and_nothing_damps() {
    let _g = serial();
    let prefix = unique_prefix("gate");
    let p = planner(&prefix, "lock-step");
    let stack = start(&prefix, "gate", 3.0, 3000);
    let bus = Bus::new(&prefix, "gate_test").unwrap();
    let mut states = bus.subscriber::<LowState>(64).unwrap();
    let mut t = 0;
    let deadline = Instant::now() + Duration::from_secs(120);
    while newest(&mut states, &mut t) < 1_000_000_000 {
        assert!(Instant::now() < deadline, "the stack did not reach 1 s");
        std::thread::sleep(Duration::from_millis(2));
    }
    // Freeze the planner for 1.5 s (below the gate's 3 s timeout): the simulation may finish
    // the 10 ms up to the next gate, and no more.
    assert!(p.signal(libc::SIGSTOP));
    std::thread::sleep(Duration::from_millis(100));
    let at_stop = newest(&mut states, &mut t);
    std::thread::sleep(Duration::from_millis(1500));
    let after = newest(&mut states, &mut t);
    assert!(p.signal(libc::SIGCONT));
    assert!(after - at_stop <= 10_000_000, "the simulation advanced {} ms while the planner was stopped", (after - at_stop) as f64 * 1e-6);
    let (bridge, tracker) = finish(stack, Duration::from_secs(180));
    let (_, pout) = p.stop(libc::SIGINT, Duration::from_secs(10));
    let plan = summary_json(&pout);
    eprintln!("gate: bridge {bridge}\ntracker {tracker}\nplanner {plan}");
    assert_eq!(bridge["fell"], false);
    assert_eq!(bridge["gates_given_up"], 0, "{bridge}");
    assert!(bridge["gates_passed"].as_u64().unwrap() >= 295, "{bridge}");
    // Damped ticks happen only before the tracker's first command (the bridge's start-up).
    assert!(bridge["damping_ticks"].as_u64().unwrap() <= 5, "{bridge}");
    assert_eq!(tracker["damping_ticks"], 0, "{tracker}");
    assert!(tracker["reanswers"].as_u64().unwrap() >= 295, "{tracker}");
    assert!(plan["final_plans"].as_u64().unwrap() >= 295, "{plan}");
}

#[test]
fn a_killed_planner_leaves_the_robot_standing_and_a_restarted_one_is_followed_again() {
    let _g = serial();
    let prefix = unique_prefix("plkill");
    let mut p = planner(&prefix, "lock-step");
    // Long enough that the simulation, running ungated and fast once the gate gives up, is still
    // going when the restarted planner answers; the test interrupts it then.
    let stack = start(&prefix, "plkill", 600.0, 1000);
    let bus = Bus::new(&prefix, "plkill_test").unwrap();
    let mut states = bus.subscriber::<LowState>(64).unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(256).unwrap();
    let mut t = 0;
    let deadline = Instant::now() + Duration::from_secs(120);
    while newest(&mut states, &mut t) < 1_000_000_000 {
        assert!(Instant::now() < deadline, "the stack did not reach 1 s");
        std::thread::sleep(Duration::from_millis(2));
    }
    p.kill();
    let killed_at = newest(&mut states, &mut t);
    // The gate gives up after 1 s; the tracker follows the last plan (0.2 s) and then stands.
    std::thread::sleep(Duration::from_millis(2500));
    let restarted_at = newest(&mut states, &mut t);
    assert!(restarted_at > killed_at + 300_000_000, "without a planner the simulation runs on (gate suspended): {killed_at} → {restarted_at}");
    let p = planner(&prefix, "lock-step");
    let mut followed_again = false;
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline && !followed_again {
        newest(&mut states, &mut t);
        while let Ok(Some(c)) = cmds.receive() {
            followed_again |= c.plan_final == 1 && c.plan_t0_robot_ns > restarted_at;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // A few more gated knots on the new planner, then stop.
    let resumed_at = newest(&mut states, &mut t);
    while Instant::now() < deadline && newest(&mut states, &mut t) < resumed_at + 200_000_000 {
        std::thread::sleep(Duration::from_millis(2));
    }
    let (bridge, tracker) = interrupt(stack);
    let (_, pout) = p.stop(libc::SIGINT, Duration::from_secs(10));
    let plan = summary_json(&pout);
    eprintln!("planner killed: bridge {bridge}\ntracker {tracker}\nplanner {plan}");
    assert_eq!(bridge["fell"], false, "{bridge}");
    assert!(followed_again, "the restarted planner's plans were not followed");
    assert_eq!(bridge["gates_given_up"], 1, "{bridge}");
    assert!(plan["final_plans"].as_u64().unwrap() > 10, "{plan}");
    assert!(bridge["max_lateral_dev_m"].as_f64().unwrap() < 0.02, "standing through the loss: {bridge}");
    // Damped ticks only at the bridge's start-up (3 here), none when the gate gives up.
    assert!(bridge["damping_ticks"].as_u64().unwrap() <= 5, "{bridge}");
    assert_eq!(tracker["damping_ticks"], 0, "{tracker}");
}

fn stand_estimate(t_ms: u64) -> EstimatedState {
    let a1 = planner::A1::a1().unwrap();
    let stand = planner::Stand::new(&a1, &robot::STAND_POSE).unwrap();
    let (q, v) = a1.chart().state_from_model(&stand.x);
    let mut e = EstimatedState::default();
    e.set_from_qv(&q, &v);
    e.robot_time_ns = t_ms * 1_000_000;
    e.contact_mask = 0b1111;
    e
}

/// Publishes `e` and returns (id, knot 0's robot time) of the first final plan after it that
/// `accept` takes, if one comes within `wait`.
fn first_final_plan(
    est: &mut msgs::TopicPublisher<EstimatedState>,
    plans: &mut msgs::TopicSubscriber<Trajectory>,
    e: &EstimatedState,
    wait: Duration,
    accept: impl Fn(&Trajectory) -> bool,
) -> Option<(u64, u64)> {
    est.publish(e).unwrap();
    let end = Instant::now() + wait;
    while Instant::now() < end {
        while let Ok(Some(p)) = plans.receive() {
            if p.final_plan == 1 && accept(&p) {
                return Some((p.trajectory_id, p.t0_robot_ns));
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    None
}

/// Publishes `e` and returns the id of the final plan that answers it (starts at its time).
fn answer(est: &mut msgs::TopicPublisher<EstimatedState>, plans: &mut msgs::TopicSubscriber<Trajectory>, e: &EstimatedState, wait: Duration) -> Option<u64> {
    first_final_plan(est, plans, e, wait, |p| p.t0_robot_ns == e.robot_time_ns).map(|(id, _)| id)
}

#[test]
fn stale_and_invalid_estimates_stop_the_plans_until_a_good_one_arrives() {
    let _g = serial();
    let prefix = unique_prefix("plbad");
    let p = planner(&prefix, "lock-step");
    let bus = Bus::new(&prefix, "plbad_test").unwrap();
    let mut est = bus.publisher::<EstimatedState>().unwrap();
    let mut plans = bus.subscriber::<Trajectory>(16).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let long = Duration::from_secs(60);
    assert!(answer(&mut est, &mut plans, &stand_estimate(0), long).is_some(), "no plan for a good estimate");
    let mut stale = stand_estimate(10);
    stale.health_flags = HEALTH_STALE_INPUT;
    assert_eq!(answer(&mut est, &mut plans, &stale, Duration::from_millis(1500)), None, "a plan from a stale estimate");
    assert!(answer(&mut est, &mut plans, &stand_estimate(20), long).is_some(), "plans did not resume");
    let mut nan = stand_estimate(30);
    nan.base_position[2] = f64::NAN;
    assert_eq!(answer(&mut est, &mut plans, &nan, Duration::from_millis(1500)), None, "a plan from a NaN estimate");
    assert!(answer(&mut est, &mut plans, &stand_estimate(40), long).is_some(), "plans did not resume after the NaN");
    let (code, out) = p.stop(libc::SIGINT, Duration::from_secs(10));
    assert_eq!(code, Some(0), "{out}");
    let s = summary_json(&out);
    eprintln!("bad estimates: {s}");
    assert_eq!(s["skipped_stale"], 1, "{s}");
    assert_eq!(s["rejected_estimates"], 1, "{s}");
    assert_eq!(s["final_plans"], 3, "{s}");
}

/// Publishes `e` and returns the robot time of knot 0 of the first final plan after it.
fn final_plan_start(
    est: &mut msgs::TopicPublisher<EstimatedState>,
    plans: &mut msgs::TopicSubscriber<Trajectory>,
    e: &EstimatedState,
    wait: Duration,
) -> Option<u64> {
    first_final_plan(est, plans, e, wait, |_| true).map(|(_, t0)| t0)
}

#[test]
fn with_a_lead_a_warm_plan_starts_ahead_of_its_estimate_and_an_older_estimate_waits() {
    let _g = serial();
    let prefix = unique_prefix("pllead");
    let cfg = temp_file("planner_lead.toml", "horizon = 20\nreal-time-iterations = 1\nstep-sizes = 4\nreal-time-lead-ms = 30\n").display().to_string();
    let p = ChildGuard::spawn(&workspace_bin("planner"), &["--log-level", "warn", "--prefix", &prefix, "--clock", "real-time", "--config", &cfg]);
    let bus = Bus::new(&prefix, "pllead_test").unwrap();
    let mut est = bus.publisher::<EstimatedState>().unwrap();
    let mut plans = bus.subscriber::<Trajectory>(64).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let long = Duration::from_secs(60);
    let ms = 1_000_000;
    // Cold: nothing to predict with, the plan starts at its state.
    assert_eq!(final_plan_start(&mut est, &mut plans, &stand_estimate(0), long), Some(0), "a cold plan starts at its estimate");
    // Warm: planned from the previous plan's prediction 30 ms (3 knots) ahead of the estimate.
    assert_eq!(final_plan_start(&mut est, &mut plans, &stand_estimate(10), long), Some(40 * ms), "a warm plan leads its estimate");
    // Before the last plan's start the robot follows that plan: no solve from this estimate.
    assert_eq!(final_plan_start(&mut est, &mut plans, &stand_estimate(20), Duration::from_millis(1500)), None, "a plan from an estimate before the last start");
    assert_eq!(final_plan_start(&mut est, &mut plans, &stand_estimate(50), long), Some(80 * ms), "the next estimate after the start leads again");
    let (code, out) = p.stop(libc::SIGINT, Duration::from_secs(10));
    assert_eq!(code, Some(0), "{out}");
    let s = summary_json(&out);
    eprintln!("lead: {s}");
    assert_eq!(s["final_plans"], 3, "{s}");
}
