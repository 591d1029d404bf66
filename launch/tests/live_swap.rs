//! Live changes of a running stack through `launch --control SOCKET` (stop-before-start), on the
//! simulated A1 in real time: planner A → planner B while standing, estimator → ground-truth relay,
//! the tracker restarted; the real planners: HiLQR MPC → Convex MPC → HiLQR MPC while standing;
//! and Convex MPC → Instant QP → Convex MPC while trotting (their gait clocks pinned to robot
//! time, `gait-start-s`).
//! The test listens to the topics itself and prints one JSON object per
//! change with the gap measured (longest silence of `Trajectory`, `EstimatedState`, `LowCmd`
//! around the change, beside the longest silence before it); the robot must not fall.

use std::os::unix::net::UnixDatagram;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use msgs::{Bus, EstimatedState, GroundTruth, LowCmd, LowState, Trajectory};
use process_tests::{serial, unique_prefix, ChildGuard};

const LAUNCH: &str = env!("CARGO_BIN_EXE_launch");

/// Arrival times of Trajectory, EstimatedState, LowCmd, and of LowState ticks the bridge damped.
type Arrivals = Arc<Mutex<[Vec<Instant>; 4]>>;

/// What the monitor saw besides arrival times: every plan's robot time and contact mask at knot
/// 0, and the true base's (robot time, x) of every GroundTruth sample.
#[derive(Default)]
struct Seen {
    plans: Vec<(u64, u8)>,
    truth: Vec<(u64, f64)>,
}

/// Longest gap between consecutive arrivals inside [from, to] (ms), counting the edges of the
/// window too (a topic silent for the whole window has a gap of the whole window).
fn max_gap_ms(times: &[Instant], from: Instant, to: Instant) -> f64 {
    let mut last = from;
    let mut gap = Duration::ZERO;
    for &t in times.iter().filter(|&&t| t >= from && t <= to) {
        gap = gap.max(t - last);
        last = t;
    }
    gap = gap.max(to.saturating_duration_since(last));
    gap.as_secs_f64() * 1e3
}

/// `overlap`: make-before-break time for the estimator and the relay (their start-up to the first
/// estimate); `tracker_overlap` for the tracker and the planners, whose start-up builds the stand
/// LQR (about 0.25 s in the dev profile).
fn stack_text(scenario: &str, overlap: f64, tracker_overlap: f64) -> String {
    format!(
        r#"
name = "swap"
[scenario]
end_on_event = true
timeout_s = 60.0
[[process]]
name = "estimator"
package = "estimator"
bin = "estimator"
swap_overlap_ms = {overlap}
[[process]]
name = "gt_relay"
package = "launch"
bin = "gt_relay"
alternative_to = "estimator"
swap_overlap_ms = {overlap}
[[process]]
name = "tracker"
package = "tracker"
bin = "tracker"
swap_overlap_ms = {tracker_overlap}
[[process]]
name = "planner"
package = "tracker"
bin = "tracker_test_planner"
args = ["--amplitude", "0.0", "--sway-s", "1e9"]
swap_overlap_ms = {tracker_overlap}
[[process]]
name = "planner_b"
package = "tracker"
bin = "tracker_test_planner"
args = ["--amplitude", "0.005", "--period-s", "2.0", "--sway-s", "1e9"]
alternative_to = "planner"
swap_overlap_ms = {tracker_overlap}
[[process]]
name = "sim_bridge"
package = "sim_bridge"
bin = "sim_bridge"
args = ["--clock", "real-time", "--scenario", "{scenario}"]
start_delay_s = 1.5
"#
    )
}

/// Run the stack, make the four changes (planner A → B, estimator → ground-truth relay, tracker
/// restarted, relay → estimator), return one JSON per change, the launcher's summary and its
/// stderr (every child's log).
fn run_swaps(tag: &str, overlap: f64, tracker_overlap: f64) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    run_changes(
        tag,
        &|scenario| stack_text(scenario, overlap, tracker_overlap),
        &["swap planner planner_b", "swap estimator gt_relay", "restart tracker", "swap gt_relay estimator"],
        overlap,
        tracker_overlap,
    )
}

/// Run the stack `stack(scenario)` (real time, 8 s stand: four changes of up to 1.7 s each fit
/// after the first second), send `changes` one by one, return one JSON per change, the
/// launcher's summary and its stderr.
fn run_changes(
    tag: &str,
    stack: &dyn Fn(&str) -> String,
    changes: &[&str],
    overlap: f64,
    tracker_overlap: f64,
) -> (Vec<serde_json::Value>, serde_json::Value, String) {
    let stand = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../sim_bridge/scenarios/stand.toml")).unwrap();
    let stand = stand.replace("duration-s = 10.0", "duration-s = 8.0");
    let timed: Vec<(f64, &str)> = changes.iter().map(|&c| (0.0, c)).collect();
    let (results, summary, log, _) = run_timed(tag, stack, &stand, &timed, overlap, tracker_overlap);
    (results, summary, log)
}

/// Run the stack `stack(scenario)` on the scenario `scenario_text` (real time), send each change
/// once the robot is under control and its robot time has reached the change's (s), return one
/// JSON per change, the launcher's summary, its stderr and what the monitor saw.
fn run_timed(
    tag: &str,
    stack: &dyn Fn(&str) -> String,
    scenario_text: &str,
    changes: &[(f64, &str)],
    overlap: f64,
    tracker_overlap: f64,
) -> (Vec<serde_json::Value>, serde_json::Value, String, Seen) {
    let prefix = unique_prefix(tag);
    let tmp = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&tmp).unwrap();
    let scenario = tmp.join("scenario.toml");
    std::fs::write(&scenario, scenario_text).unwrap();
    let stack_file = tmp.join("swap.toml");
    std::fs::write(&stack_file, stack(scenario.to_str().unwrap())).unwrap();
    let stack = stack_file;
    let control = tmp.join("control.sock");
    let me = tmp.join("test.sock");
    let sock = UnixDatagram::bind(&me).unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(10))).unwrap();

    // The test's own subscribers: arrival times of each topic.
    let arrivals: Arrivals = Arc::new(Mutex::new([Vec::new(), Vec::new(), Vec::new(), Vec::new()]));
    let seen = Arc::new(Mutex::new(Seen::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let monitor = {
        let (arrivals, seen, stop, prefix) = (arrivals.clone(), seen.clone(), stop.clone(), prefix.clone());
        std::thread::spawn(move || {
            let bus = Bus::new(&prefix, "swap_monitor").unwrap();
            let mut traj = bus.subscriber::<Trajectory>(8).unwrap();
            let mut est = bus.subscriber::<EstimatedState>(256).unwrap();
            let mut cmd = bus.subscriber::<LowCmd>(256).unwrap();
            let mut state = bus.subscriber::<LowState>(256).unwrap();
            let mut truth = bus.subscriber::<GroundTruth>(256).unwrap();
            while !stop.load(Ordering::SeqCst) {
                let now = Instant::now();
                let mut a = arrivals.lock().unwrap();
                let mut w = seen.lock().unwrap();
                while let Ok(Some(p)) = traj.receive_unvalidated() {
                    a[0].push(now);
                    w.plans.push((p.t0_robot_ns, p.knots[0].contact_mask));
                }
                while let Ok(Some(g)) = truth.receive_unvalidated() {
                    w.truth.push((g.state.robot_time_ns, g.state.base_position[0]));
                }
                drop(w);
                while let Ok(Some(_)) = est.receive_unvalidated() {
                    a[1].push(now);
                }
                while let Ok(Some(_)) = cmd.receive_unvalidated() {
                    a[2].push(now);
                }
                while let Ok(Some(ls)) = state.receive_unvalidated() {
                    if ls.motors[0].motor_mode == robot::wire::MODE_DAMPING {
                        a[3].push(now);
                    }
                }
                drop(a);
                std::thread::sleep(Duration::from_micros(200));
            }
        })
    };

    let out_dir = tmp.join("out");
    let child = ChildGuard::start(
        Command::new(LAUNCH)
            .args([
                stack.to_str().unwrap(),
                "--no-build",
                "--json",
                "--prefix",
                &prefix,
                "--control",
                control.to_str().unwrap(),
                "--out-dir",
                out_dir.to_str().unwrap(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::from(std::fs::File::create(tmp.join("stderr.log")).unwrap())),
    );
    // Wait until the robot is under control: LowCmd flowing for 1 s.
    let t0 = Instant::now();
    loop {
        let n = arrivals.lock().unwrap()[2].len();
        if n > 1000 {
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "the stack never started commanding the robot");
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut results = Vec::new();
    for &(at_s, cmd) in changes {
        let robot_now = || seen.lock().unwrap().truth.last().map_or(0.0, |t| t.0 as f64 * 1e-9);
        while robot_now() < at_s {
            assert!(t0.elapsed() < Duration::from_secs(60), "robot time never reached {at_s} s");
            std::thread::sleep(Duration::from_millis(1));
        }
        let robot_s = robot_now();
        let before = Instant::now();
        sock.send_to(cmd.as_bytes(), &control).unwrap();
        let mut buf = [0u8; 1024];
        let n = sock.recv(&mut buf).expect("no answer on the control socket");
        let done = Instant::now();
        let reply: serde_json::Value = serde_json::from_slice(&buf[..n]).unwrap();
        assert_eq!(reply["ok"], true, "{cmd}: {reply}");
        std::thread::sleep(Duration::from_millis(900));
        let a = arrivals.lock().unwrap();
        let win = (before - Duration::from_millis(50), done + Duration::from_millis(600));
        let base = (before - Duration::from_millis(650), before - Duration::from_millis(50));
        let names = ["trajectory", "estimated_state", "low_cmd"];
        let mut gaps = serde_json::Map::new();
        let mut baseline = serde_json::Map::new();
        for (i, n) in names.iter().enumerate() {
            gaps.insert(format!("{n}_gap_ms"), max_gap_ms(&a[i], win.0, win.1).into());
            baseline.insert(format!("{n}_gap_ms"), max_gap_ms(&a[i], base.0, base.1).into());
        }
        let damped = a[3].iter().filter(|&&t| t >= win.0 && t <= win.1).count();
        let r = serde_json::json!({"command": cmd, "robot_time_s": robot_s, "reply": reply, "gaps_around_change": gaps, "gaps_in_the_600_ms_before": baseline, "bridge_damped_ticks": damped});
        println!("{r}");
        results.push(r);
    }
    let (code, out) = child.finish(Duration::from_secs(60));
    stop.store(true, Ordering::SeqCst);
    let _ = monitor.join();
    let summary: serde_json::Value = out.lines().rev().find_map(|l| serde_json::from_str(l).ok()).expect("launch summary");
    let log = std::fs::read_to_string(tmp.join("stderr.log")).unwrap_or_default();
    let sim = &summary["summaries"]["sim_bridge"];
    println!(
        "{}",
        serde_json::json!({"overlap_ms": overlap, "tracker_overlap_ms": tracker_overlap, "fell": sim["fell"], "outcome": summary["outcome"], "swaps": results})
    );
    let _ = std::fs::remove_dir_all(&tmp);
    assert_eq!(code, Some(0), "{summary}");
    let seen = std::mem::take(&mut *seen.lock().unwrap());
    (results, summary, log, seen)
}

#[test]
fn make_before_break_swaps_the_planner_and_estimator_and_restarts_the_tracker_without_a_gap() {
    let _serial = serial();
    let (results, summary, log) = run_swaps("swap_mbb", 300.0, 800.0);
    let sim = &summary["summaries"]["sim_bridge"];
    assert_eq!(summary["outcome"], "scenario_end", "{summary}");
    assert_eq!(sim["fell"], false, "the robot fell: {sim}");
    let gap = |i: usize, k: &str| results[i]["gaps_around_change"][k].as_f64().unwrap();
    // Planner swap: the plans keep coming; the issue's goal is a gap of at most 20 ms, here beyond
    // the test planner's own re-planning period (50 ms of robot time, the gap measured before).
    let natural = results[0]["gaps_in_the_600_ms_before"]["trajectory_gap_ms"].as_f64().unwrap();
    assert!(gap(0, "trajectory_gap_ms") <= natural + 20.0, "{}", results[0]);
    // Estimator swaps, to the relay and back: estimates never pause for the tracker's estimator
    // timeout (50 ms): no damping.
    assert!(gap(1, "estimated_state_gap_ms") < 50.0, "{}", results[1]);
    assert!(gap(3, "estimated_state_gap_ms") < 50.0, "{}", results[3]);
    // Tracker restart: commands never pause for the bridge's command timeout (50 ms): no damping.
    assert!(gap(2, "low_cmd_gap_ms") < 50.0, "{}", results[2]);
    let after_start = log.split("scenario event event=Start").nth(1).unwrap_or("");
    assert!(!after_start.contains("estimator silent: damping"), "the tracker damped during a swap");
    for r in &results {
        assert_eq!(r["bridge_damped_ticks"], 0, "the bridge damped during {r}");
    }
}

#[test]
fn stop_before_start_bridges_the_gap_with_damping_and_says_so() {
    let _serial = serial();
    let (results, summary, log) = run_swaps("swap_sbs", 0.0, 0.0);
    let sim = &summary["summaries"]["sim_bridge"];
    assert_eq!(summary["outcome"], "scenario_end", "{summary}");
    assert_eq!(sim["fell"], false, "the robot fell: {sim}");
    // A gap over a consumer's timeout is bridged by damping: the tracker says so in its log; the
    // bridge's damped ticks are counted from LowState's motor mode (its log line is once a second
    // at most and may fall outside a short episode).
    let gap = |i: usize, k: &str| results[i]["gaps_around_change"][k].as_f64().unwrap();
    let after_start = log.split("scenario event event=Start").nth(1).unwrap_or("");
    for i in [1, 3] {
        if gap(i, "estimated_state_gap_ms") > 50.0 {
            assert!(
                after_start.contains("estimator silent: damping"),
                "a {} ms estimate gap without the tracker saying it damps ({})",
                gap(i, "estimated_state_gap_ms"),
                results[i]["command"]
            );
        }
    }
    if gap(2, "low_cmd_gap_ms") > 60.0 {
        assert!(
            results[2]["bridge_damped_ticks"].as_u64().unwrap() > 0,
            "a {} ms command gap and the bridge did not damp: {}",
            gap(2, "low_cmd_gap_ms"),
            results[2]
        );
    }
}

/// The stack of the main job in real time with both real planners: HiLQR MPC (`planner`) and the
/// Convex MPC baseline standing (`planner_convex`: its trot never starts). Make-before-break: HiLQR
/// MPC comes in 400 ms before the old planner stops (its start-up: building the problem, the first
/// solve), Convex MPC 100 ms. (With 800 ms for both, the two planners' plans alternating for that
/// long once let the robot fall.)
fn real_planners_stack(scenario: &str) -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let stand_cfg = std::env::temp_dir().join(format!("convex_stand_{}.toml", std::process::id()));
    let walk = std::fs::read_to_string(format!("{root}/baselines/config/walk.toml")).unwrap();
    std::fs::write(&stand_cfg, walk.replace("start-s = 0.5", "start-s = 1000.0")).unwrap();
    format!(
        r#"
name = "swap_planners"
[scenario]
end_on_event = true
timeout_s = 60.0
[[process]]
name = "estimator"
package = "estimator"
bin = "estimator"
[[process]]
name = "tracker"
package = "tracker"
bin = "tracker"
[[process]]
name = "planner"
package = "planner_process"
bin = "planner"
args = ["--clock", "real-time"]
swap_overlap_ms = 400
[[process]]
name = "planner_convex"
package = "baselines"
bin = "convex_mpc"
args = ["--config", "{cfg}"]
alternative_to = "planner"
swap_overlap_ms = 100
[[process]]
name = "sim_bridge"
package = "sim_bridge"
bin = "sim_bridge"
args = ["--clock", "real-time", "--scenario", "{scenario}"]
start_delay_s = 1.5
"#,
        cfg = stand_cfg.display()
    )
}

/// Not in the default run: on this 2-core machine in the dev profile the real-time HiLQR planner
/// leaves the 1 kHz loops too little (LowState→LowCmd p50 0.96 ms, p99 4.4 ms), and of 4 runs on
/// 2026-12-21 one passed, one fell and one ended 2.3 cm off with 2 damped ticks — a result about
/// the machine's load, not a swap property CI can hold. Run it where the planner has cores of its
/// own: `cargo test -p launch --test live_swap -- --ignored`.
#[test]
#[ignore = "real-time HiLQR MPC overloads 2 cores; see the doc comment"]
fn hilqr_mpc_and_convex_mpc_swap_live_while_standing_without_a_gap() {
    let _serial = serial();
    let (results, summary, log) = run_changes("swap_real", &real_planners_stack, &["swap planner planner_convex", "swap planner_convex planner"], 0.0, 800.0);
    let sim = &summary["summaries"]["sim_bridge"];
    assert_eq!(summary["outcome"], "scenario_end", "{summary}");
    assert_eq!(sim["fell"], false, "the robot fell: {sim}");
    // Into Convex MPC (it answers its first estimate at once): no plan silence beyond the outgoing
    // HiLQR planner's own replanning period before the change plus the issue's 20 ms. Into HiLQR
    // MPC: its first plan within its 0.25 s budget of starting (measured 110-135 ms in the dev
    // profile; its own replanning period here is 75-140 ms, above the issue's 20 ms, and the
    // tracker stands on its stand LQR between Convex MPC's 16 ms plans running out and HiLQR's
    // first one). The 1 kHz commands never pause, nothing damps, the robot keeps standing.
    let gap = |r: &serde_json::Value| r["gaps_around_change"]["trajectory_gap_ms"].as_f64().unwrap();
    let natural = results[0]["gaps_in_the_600_ms_before"]["trajectory_gap_ms"].as_f64().unwrap();
    assert!(gap(&results[0]) <= natural + 20.0, "{}", results[0]);
    assert!(gap(&results[1]) <= 250.0, "{}", results[1]);
    for r in &results {
        assert!(r["gaps_around_change"]["low_cmd_gap_ms"].as_f64().unwrap() < 50.0, "{r}");
        assert_eq!(r["bridge_damped_ticks"], 0, "the bridge damped during {r}");
    }
    let after_start = log.split("scenario event event=Start").nth(1).unwrap_or("");
    assert!(!after_start.contains("estimator silent: damping"), "the tracker damped during the swaps");
    assert!(sim["max_lateral_dev_m"].as_f64().unwrap() < 0.02, "standing through the swaps: {sim}");
}

/// The baselines' walk (`baselines/config/walk.toml`: stand 0.5 s, trot 0.4 s at 50 % duty,
/// ramped to 0.2 m/s by 1.5 s), with `gait-start-s = 0` prepended when `pinned`.
fn walk_config(pinned: bool) -> String {
    let walk = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../baselines/config/walk.toml")).unwrap();
    if pinned {
        format!("# The gait's time 0 is robot time 0, whenever the planner starts.\ngait-start-s = 0.0\n{walk}")
    } else {
        walk
    }
}

/// The walk's stance schedule at robot time `t` (s) for a gait whose time 0 is robot time 0
/// (`centroidal::gait::Gait::stance_mask`, settings read from the walk's config).
fn scheduled_mask(gait: &toml::Value, t: f64) -> u8 {
    let f = |k: &str| gait[k].as_float().unwrap();
    let (period, duty, start) = (f("period-s"), f("duty"), f("start-s"));
    if t < start {
        return 0b1111;
    }
    let offsets: Vec<f64> = gait["offsets"].as_array().unwrap().iter().map(|o| o.as_float().unwrap()).collect();
    (0..4).fold(0, |m, i| {
        let c = (t - start) / period - offsets[i];
        if c - c.floor() < duty {
            m | 1 << i
        } else {
            m
        }
    })
}

/// A real-time trot: Convex MPC (`planner`) and Instant QP (`planner_iqp`) on the walk's config
/// `cfg`, each coming in `overlap_ms` before the other stops (make-before-break: their start-up,
/// building the controller, hidden; both answer every estimate with a plan at once).
fn walking_stack(cfg: &std::path::Path, overlap_ms: f64) -> impl Fn(&str) -> String + '_ {
    move |scenario: &str| {
        format!(
            r#"
name = "swap_walk"
[scenario]
end_on_event = true
timeout_s = 60.0
[[process]]
name = "estimator"
package = "estimator"
bin = "estimator"
[[process]]
name = "tracker"
package = "tracker"
bin = "tracker"
[[process]]
name = "planner"
package = "baselines"
bin = "convex_mpc"
args = ["--config", "{cfg}"]
swap_overlap_ms = {overlap_ms}
[[process]]
name = "planner_iqp"
package = "baselines"
bin = "instant_qp"
args = ["--config", "{cfg}"]
alternative_to = "planner"
swap_overlap_ms = {overlap_ms}
[[process]]
name = "sim_bridge"
package = "sim_bridge"
bin = "sim_bridge"
args = ["--clock", "real-time", "--scenario", "{scenario}"]
start_delay_s = 1.5
"#,
            cfg = cfg.display()
        )
    }
}

/// Lowest mean forward speed from the first swap to the end that counts as walking on, m/s. The
/// gait commands 0.2 m/s. Measured on 2026-12-24 on this 2-core VM, dev profile, with another
/// developer's two release HiLQR walks running (load 3.5-4.5): 0.155-0.163 m/s with the swaps
/// (11 runs), 0.172-0.174 without them (4 runs; the real-time walk in the dev profile lags its
/// reference — Convex MPC's QP p99 8-16 ms here — and each incoming planner's reference starts at
/// the robot, which drops that lag: about 3 cm per swap), 0.067-0.074 with the gait clocks not
/// pinned (3 runs). The bound leaves 0.035 m/s below the slowest pinned run and 0.046 above the
/// fastest unpinned one.
const MIN_WALK_SPEED_MPS: f64 = 0.12;

/// Fraction of the plans in the 1 s after a swap whose knot-0 stance set must be the robot-time
/// schedule's. Measured: 1.0 pinned (Instant QP's sensed-contact overrides did not show), 0.31-0.44
/// not pinned (the incoming planner stands 0.5 s, then trots in the phase of its own start: after
/// the swap at 3.5 s a quarter period off).
const MIN_ON_SCHEDULE: f64 = 0.9;

/// Trots 6 s in real time, swapping Convex MPC → Instant QP at 2.0 s and back to a fresh Convex
/// MPC at 3.5 s of robot time, the gait clocks pinned (`gait-start-s = 0`) or not. Prints the
/// walk's figures as one JSON and returns the properties that failed, by name: the robot fell,
/// the walk did not go on (`MIN_WALK_SPEED_MPS`), plans left the robot-time schedule
/// (`MIN_ON_SCHEDULE`), Trajectory or LowCmd was silent for the issue's 20 ms around a swap,
/// something damped or latched its stand fallback.
fn walk_and_swap(tag: &str, pinned: bool) -> Vec<String> {
    let tmp = std::env::temp_dir().join(format!("{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let cfg = tmp.join("walk.toml");
    let cfg_text = walk_config(pinned);
    std::fs::write(&cfg, &cfg_text).unwrap();
    let gait = toml::from_str::<toml::Value>(&cfg_text).unwrap()["gait"].clone();
    let walk = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../sim_bridge/scenarios/walk_10s.toml")).unwrap();
    let scenario = walk.replace("duration-s = 10.0", "duration-s = 6.0");
    assert!(scenario.contains("duration-s = 6.0"));
    let changes = [(2.0, "swap planner planner_iqp"), (3.5, "swap planner_iqp planner")];
    let (results, summary, log, seen) = run_timed(tag, &walking_stack(&cfg, 100.0), &scenario, &changes, 0.0, 100.0);
    let _ = std::fs::remove_dir_all(&tmp);

    // Forward speed (true base, along x: the walk heads +x) from the first swap to the end.
    let from_ns = (changes[0].0 * 1e9) as u64;
    let a = seen.truth.iter().find(|s| s.0 >= from_ns).copied().expect("ground truth after the first swap");
    let b = *seen.truth.last().unwrap();
    let speed = (b.1 - a.1) / ((b.0 - a.0) as f64 * 1e-9);
    // Plans in the robot-time schedule's phase: knot 0's stance set against the walk's schedule
    // at the plan's time, in the 1 s after each swap.
    let on_schedule = |from: f64, to: f64| {
        let p: Vec<_> = seen.plans.iter().map(|&(t, m)| (t as f64 * 1e-9, m)).filter(|&(t, _)| t >= from && t < to).collect();
        p.iter().filter(|&&(t, m)| m == scheduled_mask(&gait, t)).count() as f64 / p.len().max(1) as f64
    };
    let after: Vec<f64> = results.iter().map(|r| r["robot_time_s"].as_f64().unwrap()).map(|s| on_schedule(s, s + 1.0)).collect();
    let sim = &summary["summaries"]["sim_bridge"];
    let figures = serde_json::json!({
        "gait_start_s_pinned": pinned,
        "fell": sim["fell"],
        "mean_forward_speed_mps_from_first_swap": speed,
        "bridge_mean_forward_speed_mps_second_half": sim["mean_forward_speed_mps"],
        "plans_on_schedule_1s_after_each_swap": after,
        "swaps": results.iter().map(|r| serde_json::json!({
            "command": r["command"], "robot_time_s": r["robot_time_s"],
            "trajectory_gap_ms": r["gaps_around_change"]["trajectory_gap_ms"], "low_cmd_gap_ms": r["gaps_around_change"]["low_cmd_gap_ms"],
            "trajectory_gap_before_ms": r["gaps_in_the_600_ms_before"]["trajectory_gap_ms"], "bridge_damped_ticks": r["bridge_damped_ticks"],
        })).collect::<Vec<_>>(),
    });
    println!("{figures}");

    let mut failed = Vec::new();
    if summary["outcome"] != "scenario_end" {
        failed.push(format!("outcome {}", summary["outcome"]));
    }
    if sim["fell"] != false {
        failed.push(format!("fell: {sim}"));
    }
    if speed < MIN_WALK_SPEED_MPS || speed > 0.28 {
        failed.push(format!("speed: {speed:.3} m/s from the first swap, commanded 0.2, walking on needs {MIN_WALK_SPEED_MPS}-0.28"));
    }
    for (i, f) in after.iter().enumerate() {
        if *f < MIN_ON_SCHEDULE {
            failed.push(format!("schedule: after swap {i} only {f:.2} of the plans keep the robot-time trot (needs {MIN_ON_SCHEDULE})"));
        }
    }
    for r in &results {
        let g = &r["gaps_around_change"];
        for k in ["trajectory_gap_ms", "low_cmd_gap_ms"] {
            if g[k].as_f64().unwrap() >= 20.0 {
                failed.push(format!("gap: {k} {} around `{}` (goal < 20 ms)", g[k], r["command"]));
            }
        }
        if r["bridge_damped_ticks"] != 0 {
            failed.push(format!("damping: the bridge damped during {r}"));
        }
    }
    let after_start = log.split("scenario event event=Start").nth(1).unwrap_or("");
    if after_start.contains("estimator silent: damping") {
        failed.push("damping: the tracker damped during the swaps".into());
    }
    for (name, s) in summary["summaries"].as_object().unwrap() {
        if s["fallback"] == true {
            failed.push(format!("fallback: {name} latched its stand fallback: {s}"));
        }
    }
    failed
}

/// Issue 18, item 3: planner A → planner B while walking. Convex MPC → Instant QP → Convex MPC in
/// real time while the robot trots at 0.2 m/s, both planners' gait clocks pinned to robot time
/// (`gait-start-s = 0`), so each incoming planner swings the feet the robot has in the air: no
/// fall, the walk goes on, plans keep the robot-time schedule, no silence of 20 ms, no damping.
#[test]
fn convex_mpc_and_instant_qp_swap_live_while_trotting_in_phase() {
    let _serial = serial();
    let failed = walk_and_swap("swap_walk", true);
    assert!(failed.is_empty(), "{failed:#?}");
}

/// The same swaps without `gait-start-s`: each incoming planner restarts its gait from standing
/// (two feet in the air), so the walk test above goes red, on the properties it names: the speed
/// and the schedule (not on a fall, gaps or damping: the robot puts its feet down, ramps up again
/// and trots on in the phase of the incoming planner's start).
#[test]
fn without_gait_start_s_the_walking_swap_goes_red_on_speed_and_schedule() {
    let _serial = serial();
    let failed = walk_and_swap("swap_walk_free", false);
    assert!(failed.iter().any(|f| f.starts_with("speed")), "{failed:#?}");
    assert!(failed.iter().any(|f| f.starts_with("schedule")), "{failed:#?}");
}
