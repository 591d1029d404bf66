//! The launcher starting real processes: the default stack (the main job) stands, rejects its push
//! and reports the referee's verdict; the demo stack runs to its scenario end and reports every
//! child's summary; a crashing process is restarted up to its limit and then fails the
//! stack; Ctrl-C stops everything with the summary still printed last.

use std::process::{Command, Stdio};
use std::time::Duration;

use process_tests::ChildGuard;

const LAUNCH: &str = env!("CARGO_BIN_EXE_launch");

fn last_json(out: &str) -> serde_json::Value {
    let last = out.lines().last().unwrap_or("");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("last line is not JSON ({e}):\n{out}"))
}

fn out_dir(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("hq_launch_{}_{tag}", std::process::id()))
}

fn run(args: &[&str]) -> (Option<i32>, String) {
    let dir = out_dir(&args.join("_").replace(['/', ' '], ""));
    ChildGuard::start(Command::new(LAUNCH).args(args).arg("--out-dir").arg(&dir).stdout(Stdio::piped()).stderr(Stdio::inherit()))
        .finish(Duration::from_secs(300))
}

#[test]
fn the_default_stack_stands_takes_the_push_and_reports_the_referees_summary() {
    let _serial = process_tests::serial();
    // No stack argument: the embedded default stack, the main job (binaries from
    // `cargo build --workspace --bins`, as the README's test command builds them).
    let (code, out) = run(&["--no-build", "--json"]);
    let s = last_json(&out);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(s["stack"], "stand_push", "{s}");
    assert_eq!(s["outcome"], "scenario_end", "{s}");
    assert_eq!(s["ok"], true, "{s}");
    // The referee's verdict on the true state, as the README's table shows it.
    assert_eq!(s["fell"], false, "{s}");
    assert_eq!(s["scenario_success"], true, "{s}");
    // The main job: HiLQR MPC plans the recovery from a 1.0 m/s push that the stand LQR alone
    // does not survive (`--no-planner` falls). Lock-step is deterministic (dev and release
    // agree): 0.094 m deviation, 0.002 m final offset, 0.024 m foot slip, 14 contact changes
    // (release, 2026-12-25, the stand stack's sticking feet of planner_process/config/stand.toml;
    // with the sliding feet of the walking stack 0.099, 0.010, 0.045 m). Bounds about 40 %
    // above those (the final offset at the issue's 2 cm goal), and lower bounds that say the
    // push was felt and the feet moved.
    let dev = s["max_lateral_dev_m"].as_f64().expect("max_lateral_dev_m");
    assert!((0.05..=0.13).contains(&dev), "lateral deviation {dev} m: the push must be felt and rejected\n{s}");
    assert_eq!(s["summaries"]["recorder"]["messages_by_topic"]["scenario_event"], 3, "start, push, end\n{s}");
    assert!(s["final_offset_m"].as_f64().expect("final_offset_m") < 0.02, "{s}");
    assert!(s["max_foot_slip_m"].as_f64().expect("max_foot_slip_m") < 0.033, "{s}");
    assert!(s["contact_changes"].as_u64().expect("contact_changes") > 0, "{s}");
    // The planner planned every knot, and the gate never gave up on it.
    assert_eq!(s["planner"], true, "{s}");
    assert!(s["planner_solves"].as_u64().expect("planner_solves") >= 590, "{s}");
    assert_eq!(s["gates_given_up"], 0, "{s}");
    assert!(s["gates_passed"].as_u64().unwrap() >= 590, "{s}");
    assert!(s["plan_ticks"].as_u64().unwrap() > 5000, "the tracker followed the plans\n{s}");
    assert_eq!(s["summaries"]["tracker"]["damping_ticks"], 0, "{s}");
    assert!(s["end_to_end_latency_p99_us"].as_f64().is_some_and(|l| l > 0.0), "{s}");
    assert!(s["summaries"]["tracker"]["ticks"].as_u64().unwrap() > 5000, "{s}");
    // The recording is the evidence the plots show: lossless.
    assert_eq!(s["recorder_lost"], 0, "the recorder lost samples\n{s}");
    let dir = std::path::PathBuf::from(s["out_dir"].as_str().unwrap());
    for plot in ["base_position", "gait", "foot_forces", "planner_solve_times"] {
        assert!(dir.join(format!("plots/{plot}.svg")).is_file(), "plot {plot} missing");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_10_s_stand_is_recorded_without_losing_a_sample() {
    let _serial = process_tests::serial();
    let stack = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("stacks/stand_10s.toml");
    let (code, out) = run(&[stack.to_str().unwrap(), "--no-build", "--json"]);
    let s = last_json(&out);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(s["outcome"], "scenario_end", "{s}");
    let ticks = s["summaries"]["sim_bridge"]["ticks"].as_u64().expect("sim_bridge ticks");
    assert!(ticks >= 10_000, "{s}");
    let rec = &s["summaries"]["recorder"];
    let n = |topic: &str| rec["messages_by_topic"][topic].as_u64().unwrap_or(0);
    // Every LowState and GroundTruth the bridge published, and an estimate and a command for each
    // tick (lock-step: the bridge advances only on the answer), are in the recording.
    assert_eq!(s["recorder_lost"], 0, "the recorder lost samples\n{rec}");
    assert_eq!(n("low_state"), ticks, "{rec}");
    assert_eq!(n("ground_truth"), ticks, "{rec}");
    assert!(n("estimated_state") >= ticks, "{rec}");
    assert!(n("low_cmd") >= ticks, "{rec}");
    let _ = std::fs::remove_dir_all(s["out_dir"].as_str().unwrap());
}

#[test]
fn the_demo_stack_runs_to_the_scenario_end_and_prints_the_summary_last() {
    let (code, out) = run(&["--demo", "--no-build", "--json"]);
    let s = last_json(&out);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(s["outcome"], "scenario_end");
    assert_eq!(s["ok"], true);
    assert_eq!(s["summaries"]["talker"]["sent"], 3000);
    let rx = s["summaries"]["listener"]["received"].as_u64().unwrap();
    let lost = s["summaries"]["listener"]["lost"].as_u64().unwrap();
    assert!(rx > 2900 && rx + lost <= 3000, "{s}");
    // Child output came before the summary.
    assert!(out.contains("[talker]") && out.find("[listener] summary").unwrap() < out.rfind('{').unwrap());
    // The run was recorded and the post step plotted it from the recording.
    let dir = std::path::PathBuf::from(s["out_dir"].as_str().unwrap());
    assert!(std::fs::metadata(dir.join("run.mcap")).unwrap().len() > 1000, "recording missing");
    assert!(dir.join("plots/joint_torques.svg").is_file(), "plot missing");
    let _ = std::fs::remove_dir_all(dir);
}

fn write_stack(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("hq_stack_{}_{name}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_crashing_process_is_restarted_up_to_its_limit_then_fails_the_stack() {
    let stack = write_stack(
        "crash",
        r#"
name = "crash"
[scenario]
timeout_s = 20.0
[[process]]
name = "listener"
package = "launch"
bin = "demo_listener"
args = ["--crash-after-ms", "200"]
restart = "on-failure"
max_restarts = 2
[[process]]
name = "talker"
package = "launch"
bin = "demo_talker"
args = ["--count", "100000"]
"#,
    );
    let (code, out) = run(&[stack.to_str().unwrap(), "--no-build", "--json"]);
    let s = last_json(&out);
    assert_eq!(code, Some(1));
    assert_eq!(s["outcome"], "process_failed");
    let listener = s["processes"].as_array().unwrap().iter().find(|p| p["name"] == "listener").unwrap().clone();
    assert_eq!(listener["restarts"], 2, "{s}");
    assert_eq!(listener["failed"], true);
    assert_eq!(listener["exit_code"], 3);
    let _ = std::fs::remove_file(stack);
}

#[test]
fn sigint_stops_every_child_and_still_prints_the_summary() {
    let stack = write_stack(
        "int",
        r#"
name = "int"
[[process]]
name = "talker"
package = "launch"
bin = "demo_talker"
args = ["--count", "1000000"]
"#,
    );
    let child = ChildGuard::start(
        Command::new(LAUNCH).args([stack.to_str().unwrap(), "--no-build", "--json", "--out-dir", out_dir("int").to_str().unwrap()]).stdout(Stdio::piped()),
    );
    std::thread::sleep(Duration::from_millis(800));
    let (_, text) = child.stop(libc::SIGINT, Duration::from_secs(30));
    let s = last_json(&text);
    assert_eq!(s["outcome"], "interrupted");
    // The talker got SIGTERM, stopped its loop cleanly and reported how much it sent.
    assert_eq!(s["processes"][0]["exit_code"], 0, "{s}");
    assert!(s["summaries"]["talker"]["sent"].as_u64().unwrap() > 100);
    let _ = std::fs::remove_file(stack);
}

#[test]
fn a_stopped_stack_leaves_no_shared_memory_segment_of_its_prefix() {
    let prefix = process_tests::unique_prefix("leftover");
    let (code, _) = run(&["--demo", "--no-build", "--prefix", &prefix]);
    assert_eq!(code, Some(0));
    // iceoryx2 never removes the 16-byte per-prefix `…global_mgmt` file (CI removes hqt_* files).
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&format!("{prefix}_")))
        .collect();
    for n in &left {
        let _ = std::fs::remove_file(std::path::Path::new("/dev/shm").join(n));
    }
    let segments: Vec<&String> = left.iter().filter(|n| !n.ends_with("global_mgmt")).collect();
    assert!(segments.is_empty(), "left in /dev/shm after the stack stopped: {segments:?}");
}
