//! The first closed loop with real processes: sim_bridge (lock-step, so results do not depend on
//! machine load) → estimator → tracker → sim_bridge. Verdicts come from sim_bridge's referee on the
//! true state (fell: trunk < 0.15 m, |roll| or |pitch| > 0.8 rad, or trunk-ground contact; foot
//! slip: horizontal travel of a foot in contact). A tracker that did not hold the robot, followed a
//! corrupted plan, or kept pushing after losing its estimator would fail these.

use std::time::{Duration, Instant};

use msgs::{Bus, GroundTruth, LowCmd};
use process_tests::{serial, summary_json, temp_file, unique_prefix, workspace_bin, ChildGuard};

const PLANNER: &str = "tracker_test_planner";

struct Stack {
    estimator: Option<ChildGuard>,
    tracker: ChildGuard,
    sim: ChildGuard,
}

fn start(prefix: &str, scenario: &str, clock: &str) -> Stack {
    let quiet = ["--log-level", "warn", "--prefix", prefix];
    let estimator = ChildGuard::spawn(&workspace_bin("estimator"), &quiet);
    let tracker = ChildGuard::spawn(&workspace_bin("tracker"), &quiet);
    // Let the tracker build its stand reference before the robot starts.
    std::thread::sleep(Duration::from_millis(1500));
    let mut args = quiet.to_vec();
    args.extend(["--clock", clock, "--scenario", scenario]);
    let sim = ChildGuard::spawn(&workspace_bin("sim_bridge"), &args);
    Stack { estimator: Some(estimator), tracker, sim }
}

fn finish(stack: Stack, timeout: Duration) -> serde_json::Value {
    let (code, out) = stack.sim.finish(timeout);
    assert_eq!(code, Some(0), "sim_bridge did not finish its scenario:\n{out}");
    drop(stack.estimator);
    drop(stack.tracker);
    summary_json(&out)
}

fn scenario(tag: &str, text: &str) -> String {
    temp_file(&format!("{tag}.toml"), text).display().to_string()
}

#[test]
fn the_a1_stands_for_60_s_under_sensor_noise() {
    let _g = serial();
    let prefix = unique_prefix("stand60");
    let sc = scenario("stand60", "name = \"stand 60 s\"\nduration-s = 60.0\nseed = 3\n[noise]\nenabled = true\n");
    let v = finish(start(&prefix, &sc, "lock-step"), Duration::from_secs(240));
    eprintln!("stand 60 s: {v}");
    assert_eq!(v["fell"], false);
    assert_eq!(v["success"], true);
    assert!(v["max_lateral_dev_m"].as_f64().unwrap() < 0.01, "{v}");
    assert!(v["max_foot_slip_m"].as_f64().unwrap() < 0.005, "{v}");
    assert!(v["final_offset_m"].as_f64().unwrap() < 0.01, "{v}");
    assert!(v["ticks"].as_u64().unwrap() >= 60_000);
}

#[test]
fn a_lateral_push_of_half_a_metre_per_second_is_rejected() {
    let _g = serial();
    let prefix = unique_prefix("push05");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let sc = root.join("sim_bridge/scenarios/push_lateral_0p5.toml").display().to_string();
    let v = finish(start(&prefix, &sc, "lock-step"), Duration::from_secs(120));
    eprintln!("push 0.5 m/s: {v}");
    assert_eq!(v["fell"], false);
    // The push happened and moved the robot: standing still under noise deviates < 0.01 m (the
    // 60 s stand test), this push 0.07 m (README). Without the push the test must fail.
    let dev = v["max_lateral_dev_m"].as_f64().unwrap();
    assert!(dev >= 0.03, "max lateral deviation {dev} m: the push was not felt\n{v}");
    assert!(dev <= 0.1, "{v}");
    assert!(v["max_foot_slip_m"].as_f64().unwrap() < 0.02, "{v}");
    assert!(v["final_offset_m"].as_f64().unwrap() < 0.01, "{v}");
}

/// Sway, then `then` ("stop" or "corrupt"); returns the planner's report, the LowCmd trajectory ids
/// seen over time, and the sway tracking error (RMS, m) measured on the ground truth.
fn sway_run(then: &str) -> (serde_json::Value, Vec<(f64, u64)>, f64, serde_json::Value) {
    let prefix = unique_prefix(&format!("sway_{then}"));
    let sc = scenario(&format!("sway_{then}"), "name = \"sway\"\nduration-s = 11.0\nseed = 4\n");
    let stack = start(&prefix, &sc, "lock-step");
    let bus = Bus::new(&prefix, "sway_test").unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(64).unwrap();
    let mut truth = bus.subscriber::<GroundTruth>(64).unwrap();
    let planner = ChildGuard::spawn(
        &workspace_bin(PLANNER),
        &["--prefix", &prefix, "--amplitude", "0.02", "--period-s", "4.0", "--sway-s", "6.0", "--then", then, "--then-s", "2.0"],
    );
    let (mut ids, mut ys) = (Vec::new(), Vec::new());
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(120) {
        let _ = cmds.wait(Duration::from_millis(20));
        while let Some(c) = cmds.receive().unwrap() {
            ids.push((c.robot_time_ns as f64 * 1e-9, c.trajectory_id));
        }
        while let Some(g) = truth.receive().unwrap() {
            ys.push((g.state.robot_time_ns, g.state.base_position[1]));
        }
        if ids.last().is_some_and(|l| l.0 > 10.5) {
            break;
        }
    }
    let (_, out) = planner.finish(Duration::from_secs(30));
    let report: serde_json::Value = serde_json::from_str(out.lines().last().expect("planner report")).unwrap();
    let verdict = finish(stack, Duration::from_secs(60));
    // Tracking error over the sway, skipping its first half second (the plan starts from rest).
    let (phase0, a, period, y0) = (
        report["phase0_ns"].as_u64().unwrap(),
        report["amplitude"].as_f64().unwrap(),
        report["period_s"].as_f64().unwrap(),
        report["anchor_y"].as_f64().unwrap(),
    );
    let sway_ids: Vec<u64> = ids.iter().filter(|(_, id)| *id > 0).map(|x| x.1).collect();
    assert!(!sway_ids.is_empty(), "the tracker never followed a plan");
    let t_first = ids.iter().find(|(_, id)| *id > 0).unwrap().0;
    let t_last = ids.iter().filter(|(_, id)| *id > 0).last().unwrap().0;
    let errs: Vec<f64> = ys
        .iter()
        .map(|&(t, y)| (t as f64 * 1e-9, y))
        .filter(|&(t, _)| t > t_first + 0.5 && t < t_last)
        .map(|(t, y)| y - y0 - a * (2.0 * std::f64::consts::PI / period * (t - phase0 as f64 * 1e-9)).sin())
        .collect();
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt();
    (report, ids, rms, verdict)
}

#[test]
fn a_sway_plan_is_tracked_then_the_tracker_falls_back_to_standing_when_the_planner_stops() {
    let _g = serial();
    let (report, ids, rms, verdict) = sway_run("stop");
    eprintln!("sway/stop: rms {rms:.4} m, planner {report}, verdict {verdict}");
    assert_eq!(verdict["fell"], false);
    // Stated bound: following a ±2 cm sway of period 4 s (amplitude ramped in over the first
    // period), the base stays within 1 cm RMS of it.
    assert!(rms < 0.01, "sway tracking error {rms} m");
    assert!(verdict["max_lateral_dev_m"].as_f64().unwrap() < 0.05, "{verdict}");
    // After the planner stops, the plan expires and the commands carry no trajectory (stand).
    let last = ids.last().unwrap();
    assert_eq!(last.1, 0, "tracker must fall back to standing after the plan expires");
    assert!(verdict["final_offset_m"].as_f64().unwrap() < 0.03, "{verdict}");
}

#[test]
fn a_corrupted_plan_is_rejected_and_the_last_good_one_kept() {
    let _g = serial();
    let (report, ids, _rms, verdict) = sway_run("corrupt");
    eprintln!("sway/corrupt: planner {report}, verdict {verdict}");
    assert_eq!(verdict["fell"], false);
    let last_good = report["last_good_id"].as_u64().unwrap();
    assert!(report["corrupt_sent"].as_u64().unwrap() > 10);
    assert!(ids.iter().all(|(_, id)| *id <= last_good), "a corrupted plan (id > {last_good}) was followed");
    assert!(ids.iter().any(|(_, id)| *id == last_good), "the last good plan was followed");
}

#[test]
fn killing_the_estimator_makes_the_tracker_damp() {
    let _g = serial();
    let prefix = unique_prefix("killest");
    let sc = scenario("killest", "name = \"stand\"\nduration-s = 4.0\nseed = 5\n");
    let mut stack = start(&prefix, &sc, "real-time");
    let bus = Bus::new(&prefix, "kill_test").unwrap();
    let mut cmds = bus.subscriber::<LowCmd>(64).unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    // Standing: the tracker commands joint stiffness.
    let mut stiff = false;
    while let Some(c) = cmds.receive().unwrap() {
        stiff |= c.motors.iter().all(|m| m.kp > 1.0);
    }
    assert!(stiff, "the tracker was not standing before the kill");
    stack.estimator.as_ref().unwrap().signal(libc::SIGKILL);
    let killed = Instant::now();
    let mut damped_after = None;
    while killed.elapsed() < Duration::from_secs(2) && damped_after.is_none() {
        let _ = cmds.wait(Duration::from_millis(5));
        while let Some(c) = cmds.receive().unwrap() {
            if c.motors.iter().all(|m| m.kp == 0.0 && m.kd > 0.0 && m.tau == 0.0) {
                damped_after = Some(killed.elapsed());
            }
        }
    }
    let after = damped_after.expect("the tracker never damped after the estimator died");
    eprintln!("tracker damped {:.1} ms after the estimator was killed", after.as_secs_f64() * 1e3);
    // Estimator timeout 50 ms (+ one 10 ms wait, + scheduling slack on a shared machine).
    assert!(after < Duration::from_millis(300), "{after:?}");
    stack.estimator = None;
    let _ = finish(stack, Duration::from_secs(30));
}

#[test]
fn the_estimator_process_tracks_ground_truth_while_standing_under_noise() {
    let _g = serial();
    let prefix = unique_prefix("estgt");
    let sc = scenario("estgt", "name = \"stand\"\nduration-s = 5.0\nseed = 6\n[noise]\nenabled = true\n");
    let stack = start(&prefix, &sc, "lock-step");
    let bus = Bus::new(&prefix, "estgt_test").unwrap();
    let mut est = bus.subscriber::<msgs::EstimatedState>(64).unwrap();
    let mut truth = bus.subscriber::<GroundTruth>(64).unwrap();
    let mut by_time = std::collections::HashMap::new();
    let (mut sq, mut n, mut max_h) = (0.0, 0usize, 0.0f64);
    let start_t = Instant::now();
    while start_t.elapsed() < Duration::from_secs(60) {
        let _ = est.wait(Duration::from_millis(10));
        while let Some(g) = truth.receive().unwrap() {
            by_time.insert(g.state.robot_time_ns, (g.state.base_position[2], g.state.base_linear_velocity_world));
        }
        let mut last_t = 0;
        while let Some(e) = est.receive().unwrap() {
            last_t = e.robot_time_ns;
            if e.robot_time_ns < 1_000_000_000 {
                continue; // the filter's first second
            }
            if let Some((z, v)) = by_time.get(&e.robot_time_ns) {
                max_h = max_h.max((e.base_position[2] - z).abs());
                sq += (0..3).map(|k| (e.base_linear_velocity_world[k] - v[k]).powi(2)).sum::<f64>();
                n += 1;
            }
        }
        if last_t >= 4_900_000_000 {
            break;
        }
    }
    let _ = finish(stack, Duration::from_secs(30));
    let rms = (sq / n.max(1) as f64).sqrt();
    eprintln!("estimator vs ground truth over {n} paired samples: height error max {max_h:.6} m, velocity RMS {rms:.5} m/s");
    assert!(n > 1000, "paired samples: {n}");
    // Near the published figures (README "Estimator vs ground truth": stand height error 3e-5 m,
    // velocity RMS 0.0010 m/s), with the margins of estimator/tests/accuracy.rs: 3x on the height
    // (tens of µm), +50 % on the velocity RMS. This run measured 2e-5 m and 0.00099 m/s.
    assert!(max_h <= 3.0 * 3e-5, "height error {max_h} m (published 3e-5)");
    assert!(rms <= 1.5 * 0.0010, "velocity RMS {rms} m/s (published 0.0010)");
}
