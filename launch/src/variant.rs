//! One stack file, several runs: the command-line variations of a stack (`--push V`,
//! `--push-at T`, `--clock lockstep|realtime`, `--no-planner`) resolved into the arguments the
//! processes get.
//!
//! - `{clock}` in arguments becomes `lock-step` or `real-time` (the stack's `[scenario] clock`,
//!   or `--clock`);
//! - `[[process.when]]` tables add arguments only under a clock and/or with a planner in the
//!   stack (e.g. the bridge's lock-step gate, which needs both; the longer liveness timeouts of
//!   a simulation that pauses while the planner solves);
//! - `--no-planner` drops every process with `role = "planner"` (and its alternatives): the
//!   tracker then stands on its own stand LQR;
//! - `{scenario}` becomes the stack's `[scenario] file` (relative to the checkout) or the
//!   `--scenario FILE` that overrides it (relative to the working directory: a file a tool such as
//!   `experiments` wrote for one run), or, with `--push` / `--push-at`, a copy of that file written
//!   to the run's output directory with its pushes replaced by one lateral push (world +y, to the
//!   robot's left as in the paper's Table II).

use crate::stack::{ProcessSpec, StackSpec};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The clock a stack runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StackClock {
    /// Deterministic lock-step (the default).
    #[default]
    LockStep,
    /// Wall clock.
    RealTime,
}

impl StackClock {
    /// The spelling the processes' `--clock` flags take.
    pub fn as_arg(self) -> &'static str {
        match self {
            StackClock::LockStep => "lock-step",
            StackClock::RealTime => "real-time",
        }
    }

    /// `lockstep` / `lock-step` / `realtime` / `real-time`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "lockstep" | "lock-step" => Ok(StackClock::LockStep),
            "realtime" | "real-time" => Ok(StackClock::RealTime),
            o => Err(format!("--clock lockstep|realtime, not `{o}`")),
        }
    }
}

/// Arguments added under conditions.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionalArgs {
    /// Only on this clock (absent: either).
    #[serde(default)]
    pub clock: Option<StackClock>,
    /// Only with (true) or without (false) a planner in the stack (absent: either).
    #[serde(default)]
    pub planner: Option<bool>,
    /// The arguments (placeholders allowed).
    pub args: Vec<String>,
}

/// The command-line variations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    /// Lateral push speed, m/s (replaces the scenario's pushes).
    pub push: Option<f64>,
    /// Push time, s (default: the scenario's first push time, else 2 s).
    pub push_at: Option<f64>,
    /// Clock override.
    pub clock: Option<StackClock>,
    /// Drop the planner.
    pub no_planner: bool,
    /// Scenario file to run instead of the stack's `[scenario] file` (`--push` / `--push-at`
    /// still apply on top of it).
    pub scenario: Option<PathBuf>,
    /// Whether the 1 kHz loops (`rt_priority`) are asked for SCHED_FIFO. Default
    /// [`FifoMode::Off`] (a library caller such as `launch systemd` leaves it to the units).
    pub fifo: FifoMode,
    /// `PROCESS.KEY=VALUE` overrides of the processes' settings: `--set KEY=VALUE` appended to
    /// PROCESS's arguments (`msgs::process::load_config_with`), e.g.
    /// `planner.real-time-iterations=2`.
    pub sets: Vec<String>,
}

/// When `launch` asks the processes with an `rt_priority` for SCHED_FIFO (`--fifo-priority N`,
/// which each applies to its control thread and warns if the kernel refuses), as the robot's
/// systemd units run them (`CPUSchedulingPolicy=fifo`). The planner never gets it.
///
/// Why real time wants it: on 2 cores the planner's rollout threads otherwise share the CPU
/// with the simulated robot, the estimator and the tracker at equal priority, and those 1 kHz
/// loops lose ticks — a simulation artefact the robot, whose loops are FIFO, does not have
/// (measured on the main job at 1.0 m/s: without it the tracker ran 5 419 of 6 000 ticks and the
/// bridge's state-to-command latency p99 was 4.5 ms; with it 5 995 and 1.0 ms). Lock-step results
/// do not depend on scheduling, so `auto` leaves them alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FifoMode {
    /// FIFO on the real-time clock, not in lock-step (the `launch` command's default).
    Auto,
    /// Always.
    On,
    /// Never.
    #[default]
    Off,
}

impl FifoMode {
    /// `auto` / `on` / `off`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "auto" => Ok(FifoMode::Auto),
            "on" => Ok(FifoMode::On),
            "off" => Ok(FifoMode::Off),
            o => Err(format!("--fifo auto|on|off, not `{o}`")),
        }
    }

    /// Whether this user may run a thread at SCHED_FIFO `priority` (CAP_SYS_NICE, or an
    /// RLIMIT_RTPRIO that high): tried on a thread of our own, which then exits.
    pub fn permitted(priority: u8) -> Result<(), String> {
        std::thread::spawn(move || {
            let param = libc::sched_param { sched_priority: i32::from(priority) };
            // SAFETY: sched_setscheduler on the calling thread (pid 0) with a valid param struct.
            let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
            if rc == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error().to_string())
            }
        })
        .join()
        .unwrap_or_else(|_| Err("the probe thread panicked".into()))
    }

    /// Whether it applies on `clock`.
    pub fn applies(self, clock: StackClock) -> bool {
        match self {
            FifoMode::Auto => clock == StackClock::RealTime,
            FifoMode::On => true,
            FifoMode::Off => false,
        }
    }
}

/// What a variation resolved to.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The clock.
    pub clock: StackClock,
    /// The scenario file the run uses, if the stack names one.
    pub scenario: Option<PathBuf>,
    /// Whether a planner runs.
    pub planner: bool,
    /// Whether the processes with an `rt_priority` were given `--fifo-priority`.
    pub fifo: bool,
}

fn is_planner(p: &ProcessSpec) -> bool {
    p.role.as_deref() == Some("planner")
}

/// Rewrites a scenario file's text: its pushes become one lateral push at `at` s of `speed`.
pub fn with_lateral_push(text: &str, speed: Option<f64>, at: Option<f64>) -> Result<String, String> {
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| format!("scenario: {e}"))?;
    let first = doc.get("push").and_then(|p| p.as_array()).and_then(|a| a.first()).and_then(|p| p.as_table()).cloned();
    let get = |k: &str| first.as_ref().and_then(|t| t.get(k)).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
    let speed = speed.or(get("speed-mps")).ok_or("--push-at needs --push: the scenario has no push to move")?;
    let at = at.or(get("time-s")).unwrap_or(2.0);
    if !(speed.is_finite() && speed >= 0.0 && at.is_finite() && at >= 0.0) {
        return Err(format!("push {speed} m/s at {at} s: both must be finite and ≥ 0"));
    }
    if let Some(d) = doc.get("duration-s").and_then(|v| v.as_float()) {
        if at >= d {
            return Err(format!("push at {at} s is after the scenario's end ({d} s)"));
        }
    }
    if speed == 0.0 {
        doc.remove("push");
    } else {
        let mut push = toml::Table::new();
        push.insert("time-s".into(), toml::Value::Float(at));
        push.insert("speed-mps".into(), toml::Value::Float(speed));
        push.insert("direction".into(), toml::Value::Array(vec![0.0.into(), 1.0.into(), 0.0.into()]));
        doc.insert("push".into(), toml::Value::Array(vec![toml::Value::Table(push)]));
    }
    let name = doc.get("name").and_then(|v| v.as_str()).unwrap_or("scenario").to_string();
    doc.insert("name".into(), toml::Value::String(format!("{name} [launch: lateral push {speed} m/s at {at} s]")));
    toml::to_string(&doc).map_err(|e| e.to_string())
}

impl StackSpec {
    /// Applies the variations: drops the planner if asked, appends the conditional arguments,
    /// substitutes `{clock}` and `{scenario}` (writing a rewritten scenario under `out`).
    pub fn resolve(&mut self, opts: &RunOptions, root: &Path, out: &Path) -> Result<Resolved, String> {
        let clock = opts.clock.unwrap_or(self.scenario.clock);
        if opts.no_planner {
            let planners: Vec<String> = self.processes.iter().filter(|p| is_planner(p)).map(|p| p.name.clone()).collect();
            if planners.is_empty() {
                return Err("--no-planner: the stack has no process with role = \"planner\"".into());
            }
            self.processes.retain(|p| !is_planner(p) && !p.alternative_to.as_ref().is_some_and(|a| planners.contains(a)));
        }
        let planner = self.processes.iter().any(|p| is_planner(p) && p.alternative_to.is_none());
        // A --scenario file is checked here (a typo would otherwise surface as a bridge that
        // exits at start-up); the stack's own file may name an installed path (`launch systemd`
        // resolves against the share directory of the robot computer).
        if let Some(f) = opts.scenario.as_ref().filter(|f| !f.is_file()) {
            return Err(format!("--scenario: {} does not exist", f.display()));
        }
        let source = match (&opts.scenario, &self.scenario.file) {
            (Some(f), _) => Some(f.clone()),
            (None, Some(f)) => Some(root.join(f)),
            (None, None) => None,
        };
        let scenario = match source {
            None if opts.push.is_some() || opts.push_at.is_some() => {
                return Err("--push: the stack names no [scenario] file (and no --scenario was given)".into())
            }
            None => None,
            Some(src) => {
                if opts.push.is_some() || opts.push_at.is_some() {
                    let text = std::fs::read_to_string(&src).map_err(|e| format!("{}: {e}", src.display()))?;
                    let new = with_lateral_push(&text, opts.push, opts.push_at)?;
                    let dst = out.join("scenario.toml");
                    if dst == src {
                        return Err(format!(
                            "--push would overwrite the --scenario file {} itself: put it elsewhere than the run's output directory",
                            src.display()
                        ));
                    }
                    std::fs::write(&dst, new).map_err(|e| format!("{}: {e}", dst.display()))?;
                    Some(dst)
                } else {
                    Some(src)
                }
            }
        };
        for item in &opts.sets {
            let (name, setting) = item
                .split_once('.')
                .filter(|(n, s)| !n.is_empty() && s.contains('='))
                .ok_or_else(|| format!("--set {item}: expected PROCESS.KEY=VALUE (e.g. planner.real-time-iterations=2)"))?;
            let mut found = false;
            for p in self.processes.iter_mut().filter(|p| p.name == name) {
                p.args.extend(["--set".to_string(), setting.to_string()]);
                found = true;
            }
            if !found {
                let names: Vec<&str> = self.processes.iter().map(|p| p.name.as_str()).collect();
                return Err(format!("--set {item}: the stack has no process `{name}` (it has {})", names.join(", ")));
            }
        }
        let scenario_arg = scenario.as_ref().map(|p| p.display().to_string());
        let fifo = opts.fifo.applies(clock);
        for p in &mut self.processes {
            if let Some(prio) = p.rt_priority.filter(|_| fifo && !p.args.iter().any(|a| a == "--fifo-priority")) {
                p.args.extend(["--fifo-priority".to_string(), prio.to_string()]);
            }
            for w in &p.when {
                if w.clock.is_none_or(|c| c == clock) && w.planner.is_none_or(|want| want == planner) {
                    p.args.extend(w.args.iter().cloned());
                }
            }
            for a in &mut p.args {
                *a = a.replace("{clock}", clock.as_arg());
                if a.contains("{scenario}") {
                    let s = scenario_arg.as_deref().ok_or_else(|| format!("`{}` uses {{scenario}} but the stack names no [scenario] file", p.name))?;
                    *a = a.replace("{scenario}", s);
                }
            }
        }
        Ok(Resolved { clock, scenario, planner, fifo })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STACK: &str = r#"
name = "t"
[scenario]
file = "sim_bridge/scenarios/push_lateral_1p0.toml"
[[process]]
name = "planner"
package = "planner_process"
bin = "planner"
role = "planner"
args = ["--clock", "{clock}"]
[[process]]
name = "sim_bridge"
package = "sim_bridge"
bin = "sim_bridge"
args = ["--clock", "{clock}", "--scenario", "{scenario}"]
[[process.when]]
clock = "lock-step"
planner = true
args = ["--wait-for-trajectory"]
"#;

    fn root() -> PathBuf {
        crate::binaries::workspace_root().expect("checkout")
    }

    #[test]
    fn the_gate_needs_lock_step_and_a_planner() {
        let out = std::env::temp_dir();
        let mut s = StackSpec::parse(STACK).unwrap();
        let r = s.resolve(&RunOptions::default(), &root(), &out).unwrap();
        assert_eq!((r.clock, r.planner), (StackClock::LockStep, true));
        let bridge = &s.processes[1].args;
        assert_eq!(bridge[1], "lock-step");
        assert!(bridge[3].ends_with("sim_bridge/scenarios/push_lateral_1p0.toml"));
        assert_eq!(bridge.last().unwrap(), "--wait-for-trajectory");
        for opts in [RunOptions { clock: Some(StackClock::RealTime), ..Default::default() }, RunOptions { no_planner: true, ..Default::default() }] {
            let mut s = StackSpec::parse(STACK).unwrap();
            s.resolve(&opts, &root(), &out).unwrap();
            let bridge = s.processes.iter().find(|p| p.name == "sim_bridge").unwrap();
            assert!(!bridge.args.iter().any(|a| a == "--wait-for-trajectory"), "{opts:?}");
            assert_eq!(s.processes.iter().any(|p| p.name == "planner"), !opts.no_planner);
        }
    }

    #[test]
    fn the_1khz_loops_ask_for_fifo_in_real_time_and_the_planner_never() {
        let fifo_args = |opts: RunOptions| {
            let mut s = StackSpec::parse(&STACK.replace("bin = \"sim_bridge\"\n", "bin = \"sim_bridge\"\nrt_priority = 90\n")).unwrap();
            let r = s.resolve(&opts, &root(), &std::env::temp_dir()).unwrap();
            let has = |n: &str| s.processes.iter().find(|p| p.name == n).unwrap().args.windows(2).any(|w| w == ["--fifo-priority", "90"]);
            let planner_has = s.processes.iter().find(|p| p.name == "planner").unwrap().args.iter().any(|a| a == "--fifo-priority");
            (r.fifo, has("sim_bridge"), planner_has)
        };
        let rt = Some(StackClock::RealTime);
        assert_eq!(fifo_args(RunOptions { clock: rt, fifo: FifoMode::Auto, ..Default::default() }), (true, true, false));
        assert_eq!(fifo_args(RunOptions { fifo: FifoMode::Auto, ..Default::default() }), (false, false, false), "lock-step");
        assert_eq!(fifo_args(RunOptions { fifo: FifoMode::On, ..Default::default() }), (true, true, false));
        assert_eq!(fifo_args(RunOptions { clock: rt, fifo: FifoMode::Off, ..Default::default() }), (false, false, false));
        assert_eq!(fifo_args(RunOptions { clock: rt, ..Default::default() }), (false, false, false), "the library default leaves scheduling alone");
    }

    #[test]
    fn settings_overrides_go_to_the_named_process() {
        let mut s = StackSpec::parse(STACK).unwrap();
        let sets = vec!["planner.real-time-iterations=2".to_string(), "planner.weights.position-xy=1000".into()];
        s.resolve(&RunOptions { sets, ..Default::default() }, &root(), &std::env::temp_dir()).unwrap();
        let planner = &s.processes.iter().find(|p| p.name == "planner").unwrap().args;
        assert_eq!(planner[2..], ["--set", "real-time-iterations=2", "--set", "weights.position-xy=1000"]);
        assert!(!s.processes.iter().find(|p| p.name == "sim_bridge").unwrap().args.iter().any(|a| a == "--set"));
        for bad in ["tracker.kp=1", "planner", "planner.x", ".x=1"] {
            let mut s = StackSpec::parse(STACK).unwrap();
            let e = s.resolve(&RunOptions { sets: vec![bad.into()], ..Default::default() }, &root(), &std::env::temp_dir()).unwrap_err();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn a_push_option_rewrites_the_scenario_into_the_run_directory() {
        let out = std::env::temp_dir().join(format!("launch_variant_{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let mut s = StackSpec::parse(STACK).unwrap();
        let r = s.resolve(&RunOptions { push: Some(1.5), push_at: Some(2.5), ..Default::default() }, &root(), &out).unwrap();
        let path = r.scenario.unwrap();
        assert_eq!(path, out.join("scenario.toml"));
        let doc: toml::Table = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let push = doc["push"].as_array().unwrap();
        assert_eq!(push.len(), 1);
        assert_eq!(push[0]["speed-mps"].as_float(), Some(1.5));
        assert_eq!(push[0]["time-s"].as_float(), Some(2.5));
        assert_eq!(push[0]["direction"].as_array().unwrap()[1].as_float(), Some(1.0));
        assert_eq!(doc["duration-s"].as_float(), Some(6.0), "the rest of the scenario is kept");
        std::fs::remove_dir_all(&out).unwrap();
    }

    #[test]
    fn impossible_variations_are_refused() {
        let base = "name='x'\nduration-s = 6.0\n[[push]]\ntime-s = 2.0\nspeed-mps = 1.0\ndirection = [0.0, 1.0, 0.0]\n";
        assert!(with_lateral_push(base, Some(1.0), Some(7.0)).unwrap_err().contains("after the scenario's end"));
        assert!(with_lateral_push(base, Some(f64::NAN), None).is_err());
        assert!(with_lateral_push("name='x'\n", None, Some(1.0)).is_err());
        let none = with_lateral_push(base, Some(0.0), None).unwrap();
        assert!(!none.contains("[[push]]"));
        let mut s = StackSpec::parse("name='x'\n[[process]]\nname='a'\npackage='p'\nbin='b'\n").unwrap();
        assert!(s.resolve(&RunOptions { no_planner: true, ..Default::default() }, &root(), &std::env::temp_dir()).is_err());
    }

    #[test]
    fn a_scenario_option_replaces_the_stacks_file_and_pushes_still_apply_on_top() {
        let out = std::env::temp_dir().join(format!("launch_variant_scenario_{}", std::process::id()));
        let run = out.join("run");
        std::fs::create_dir_all(&run).unwrap();
        let own = out.join("own.toml");
        std::fs::write(&own, "name = 'own'\nduration-s = 3.0\nseed = 11\n[[motor-block]]\ntime-s = 1.0\nduration-s = 0.15\n").unwrap();
        // Alone: the bridge gets exactly that file, not the stack's.
        let mut s = StackSpec::parse(STACK).unwrap();
        let r = s.resolve(&RunOptions { scenario: Some(own.clone()), ..Default::default() }, &root(), &run).unwrap();
        assert_eq!(r.scenario.as_deref(), Some(own.as_path()));
        let bridge = &s.processes[1].args;
        assert_eq!(bridge[3], own.display().to_string(), "{bridge:?}");
        // With a push: the rewrite starts from the --scenario file (its seed, duration, block).
        let mut s = StackSpec::parse(STACK).unwrap();
        let opts = RunOptions { scenario: Some(own.clone()), push: Some(1.0), push_at: Some(2.0), ..Default::default() };
        let r = s.resolve(&opts, &root(), &run).unwrap();
        let doc: toml::Table = toml::from_str(&std::fs::read_to_string(r.scenario.unwrap()).unwrap()).unwrap();
        assert_eq!((doc["seed"].as_integer(), doc["duration-s"].as_float()), (Some(11), Some(3.0)));
        assert_eq!(doc["motor-block"].as_array().unwrap().len(), 1);
        assert_eq!(doc["push"].as_array().unwrap()[0]["speed-mps"].as_float(), Some(1.0));
        // A missing file is named, not passed on to the bridge.
        let mut s = StackSpec::parse(STACK).unwrap();
        let e = s.resolve(&RunOptions { scenario: Some(out.join("nosuch.toml")), ..Default::default() }, &root(), &run).unwrap_err();
        assert!(e.contains("nosuch.toml"), "{e}");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
