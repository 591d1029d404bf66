//! The launcher starting real processes: the default stack runs to its scenario end and reports
//! every child's summary; a crashing process is restarted up to its limit and then fails the
//! stack; Ctrl-C stops everything with the summary still printed last.

use std::process::{Command, Stdio};
use std::time::Duration;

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
    let out = Command::new(LAUNCH).args(args).arg("--out-dir").arg(&dir).stderr(Stdio::inherit()).output().expect("run launch");
    (out.status.code(), String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn default_stack_runs_to_the_scenario_end_and_prints_the_summary_last() {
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
    let child = Command::new(LAUNCH)
        .args([stack.to_str().unwrap(), "--no-build", "--json", "--out-dir", out_dir("int").to_str().unwrap()])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let s = last_json(&text);
    assert_eq!(s["outcome"], "interrupted");
    // The talker got SIGTERM, stopped its loop cleanly and reported how much it sent.
    assert_eq!(s["processes"][0]["exit_code"], 0, "{s}");
    assert!(s["summaries"]["talker"]["sent"].as_u64().unwrap() > 100);
    let _ = std::fs::remove_file(stack);
}
