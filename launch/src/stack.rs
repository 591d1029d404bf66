//! The stack file: which processes to start, how, and when the scenario ends.

use serde::{Deserialize, Serialize};

/// What to do when a process exits on its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Leave it stopped; a non-zero exit fails the stack.
    #[default]
    Never,
    /// Restart after a non-zero exit or a signal, up to `max_restarts` times.
    OnFailure,
    /// Restart after any exit, up to `max_restarts` times.
    Always,
}

/// One process of the stack.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// Tag shown in front of its log lines and in the summary.
    pub name: String,
    /// Cargo package that builds the binary (used to build it when missing or stale).
    pub package: String,
    /// Binary name.
    pub bin: String,
    /// Arguments (the launcher appends `--prefix <stack prefix>`).
    #[serde(default)]
    pub args: Vec<String>,
    /// Restart policy.
    #[serde(default)]
    pub restart: RestartPolicy,
    /// Largest number of restarts before the process counts as failed.
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// Delay before the first start, s.
    #[serde(default)]
    pub start_delay_s: f64,
    /// Whether the launcher appends `--prefix` (off for programs that do not speak the topics).
    #[serde(default = "yes")]
    pub pass_prefix: bool,
    /// CPU cores this process runs on (systemd `CPUAffinity=`); empty: any.
    #[serde(default)]
    pub cores: Vec<usize>,
    /// SCHED_FIFO priority (1-99) for a 1 kHz loop (`CPUSchedulingPolicy=fifo`, `LimitRTPRIO=`);
    /// absent: normal priority, no realtime (e.g. the planner, whose workers would inherit FIFO).
    #[serde(default)]
    pub rt_priority: Option<u8>,
    /// Whether the binary speaks systemd's notify protocol (`msgs::process::SystemdNotify`):
    /// `Type=notify` with `WatchdogSec=`; false writes `Type=exec` without a watchdog.
    #[serde(default = "yes")]
    pub notify: bool,
    /// systemd `WatchdogSec=`, s (0: none). A liveness backstop (systemd is ~250 ms late), not
    /// the processes' millisecond data-age watchdogs.
    #[serde(default = "default_watchdog_s")]
    pub watchdog_s: f64,
    /// `TimeoutStopSec=`, s: SIGTERM, then SIGKILL after this (longer than the hal's damping tail).
    #[serde(default = "default_stop_timeout_s")]
    pub stop_timeout_s: f64,
    /// `ExecStopPost=`: a command (binary name, then arguments) run after every stop, crash or
    /// watchdog kill, e.g. `["launch", "damp", …]` for the hal.
    #[serde(default)]
    pub stop_post: Vec<String>,
    /// This entry is an alternative to the named process (same topics, e.g. another planner):
    /// `launch` does not start it; systemd units make the pair `Conflicts=` with one ordering edge,
    /// and the target wants only the primary.
    #[serde(default)]
    pub alternative_to: Option<String>,
    /// Whether it talks to the network (the hal's UDP): otherwise the unit gets AF_UNIX only.
    #[serde(default)]
    pub network: bool,
    /// Live swap / restart by `launch --control` with this process coming in: 0 (the default) is
    /// stop-before-start; above 0, make-before-break: it starts while the old one still runs,
    /// which is stopped this many ms later (its start-up to the first sample). Only for processes
    /// whose topics allow two publishers (`Trajectory`, `EstimatedState`, `LowCmd`; never a
    /// `LowState` publisher, which allows one).
    #[serde(default)]
    pub swap_overlap_ms: f64,
    /// What the process is for, where a variation needs to know (`"planner"`: dropped by
    /// `--no-planner`, and its presence enables `[[process.when]] planner = true`).
    #[serde(default)]
    pub role: Option<String>,
    /// Arguments added only under a clock and/or with a planner (see [`crate::variant`]).
    #[serde(default)]
    pub when: Vec<crate::variant::ConditionalArgs>,
}

fn default_max_restarts() -> u32 {
    3
}

fn default_watchdog_s() -> f64 {
    1.0
}

fn default_stop_timeout_s() -> f64 {
    3.0
}

/// Where `launch systemd` installs things on the robot computer.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct SystemdSpec {
    /// Unit names: `<unit-prefix>-<process>@.service`, `<unit-prefix>@.target`.
    pub unit_prefix: String,
    /// Directory holding the installed binaries.
    pub bin_dir: String,
    /// The one system user (and group) of every process.
    pub user: String,
    /// Runtime directory: iceoryx2's root path is `<run-dir>/iox2/` (tmpfiles.d).
    pub run_dir: String,
    /// Configuration: the working directory (`config/iceoryx2.toml`) and `<prefix>.env` files.
    pub config_dir: String,
    /// `{out}` in arguments becomes `<state-dir>/<prefix>` (systemd `StateDirectory=`).
    pub state_dir: String,
    /// `{root}` in arguments (shipped files such as scenarios) becomes this.
    pub share_dir: String,
}

impl Default for SystemdSpec {
    fn default() -> Self {
        Self {
            unit_prefix: "hilqr".into(),
            bin_dir: "/usr/local/bin".into(),
            user: "hilqr".into(),
            run_dir: "/run/hilqr".into(),
            config_dir: "/etc/hilqr".into(),
            state_dir: "/var/lib/hilqr".into(),
            share_dir: "/usr/local/share/hilqr".into(),
        }
    }
}

fn yes() -> bool {
    true
}

/// When the scenario is over.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// End when a `ScenarioEvent` of kind `End` arrives.
    #[serde(default = "yes")]
    pub end_on_event: bool,
    /// End with outcome "timeout" after this many seconds (0: never).
    #[serde(default)]
    pub timeout_s: f64,
    /// The simulator's scenario file, relative to the checkout: `{scenario}` in arguments
    /// (`--push` rewrites a copy of it).
    #[serde(default)]
    pub file: Option<String>,
    /// The clock: `{clock}` in arguments, and the `[[process.when]] clock` conditions.
    #[serde(default)]
    pub clock: crate::variant::StackClock,
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        Self { end_on_event: true, timeout_s: 0.0, file: None, clock: Default::default() }
    }
}

/// A command run after the stack has stopped (e.g. plotting the recording).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostSpec {
    /// Tag for its output.
    pub name: String,
    /// Cargo package that builds the binary.
    pub package: String,
    /// Binary name.
    pub bin: String,
    /// Arguments (placeholders `{out}` and `{prefix}` are substituted).
    #[serde(default)]
    pub args: Vec<String>,
}

/// A stack file.
///
/// In every `args` list, `{out}` is replaced by the run's output directory (`--out-dir`, default
/// `out/<stack name>`) and `{prefix}` by the stack prefix.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StackSpec {
    /// Stack name (summary and logs).
    pub name: String,
    /// Fixed prefix; when absent, the launcher makes one unique to this run.
    #[serde(default)]
    pub prefix: Option<String>,
    /// Scenario control.
    #[serde(default)]
    pub scenario: ScenarioSpec,
    /// Processes, started in order.
    #[serde(rename = "process")]
    pub processes: Vec<ProcessSpec>,
    /// Commands run in order after the stack stopped.
    #[serde(default, rename = "post")]
    pub post: Vec<PostSpec>,
    /// Top-level keys of the `--json` summary: name → "process.key" of a child's summary.
    #[serde(default)]
    pub summary: std::collections::BTreeMap<String, String>,
    /// Installation as systemd units (`launch systemd`).
    #[serde(default)]
    pub systemd: SystemdSpec,
}

/// Substitute `{out}`, `{prefix}` and `{root}` (the source checkout the launcher was built from,
/// for shipped files such as scenarios) in `args`.
pub fn expand_args(args: &[String], out: &str, prefix: &str) -> Vec<String> {
    let root = crate::binaries::workspace_root().map(|p| p.display().to_string()).unwrap_or_else(|| ".".into());
    args.iter().map(|a| a.replace("{out}", out).replace("{prefix}", prefix).replace("{root}", &root)).collect()
}

/// Look `path` ("process.key") up in the children's summaries.
pub fn lookup<'a>(summaries: &'a std::collections::BTreeMap<String, serde_json::Value>, path: &str) -> Option<&'a serde_json::Value> {
    let (process, key) = path.split_once('.')?;
    summaries.get(process)?.get(key)
}

/// The stack `cargo run -p launch` runs without arguments: the simulated A1 standing and
/// catching a 1.0 m/s lateral push with HiLQR MPC (sim_bridge lock-step with the planner gate,
/// estimator, planner, tracker, recorder).
pub const DEFAULT_STACK: &str = include_str!("../stacks/stand_push.toml");

/// The IPC demo stack (talker and listener), `launch/stacks/demo.toml`.
pub const DEMO_STACK: &str = include_str!("../stacks/demo.toml");

impl StackSpec {
    /// Parse a stack file's text.
    pub fn parse(text: &str) -> Result<Self, String> {
        let s: StackSpec = toml::from_str(text).map_err(|e| e.to_string())?;
        if s.processes.is_empty() {
            return Err("a stack needs at least one [[process]]".into());
        }
        let mut names: Vec<&str> = s.processes.iter().map(|p| p.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("process name `{}` appears twice", w[0]));
        }
        for p in &s.processes {
            if let Some(a) = &p.alternative_to {
                if !s.processes.iter().any(|q| &q.name == a && q.alternative_to.is_none()) {
                    return Err(format!("`{}` is an alternative to `{a}`, which is not a (primary) process of the stack", p.name));
                }
            }
            if p.rt_priority.is_some_and(|r| !(1..=99).contains(&r)) {
                return Err(format!("`{}`: rt_priority must be 1-99", p.name));
            }
        }
        Ok(s)
    }

    /// The processes `launch` starts: every entry except the alternatives.
    pub fn launched(&self) -> Vec<ProcessSpec> {
        self.processes.iter().filter(|p| p.alternative_to.is_none()).cloned().collect()
    }

    /// A stack shipped with the launcher, by name (`stand_push`, `stand_10s`, `demo`, `robot`).
    pub fn shipped(name: &str) -> Option<&'static str> {
        SHIPPED_STACKS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }
}

/// Stacks embedded in the launcher: (name, stack file text).
pub const SHIPPED_STACKS: [(&str, &str); 5] = [
    ("stand_push", DEFAULT_STACK),
    ("stand_10s", include_str!("../stacks/stand_10s.toml")),
    ("demo", DEMO_STACK),
    ("robot", include_str!("../stacks/robot.toml")),
    ("soak", include_str!("../stacks/soak.toml")),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_stack_is_the_simulated_push_and_records_its_run() {
        let s = StackSpec::parse(DEFAULT_STACK).unwrap();
        assert_eq!(s.name, "stand_push");
        let names: Vec<&str> = s.processes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["recorder", "estimator", "planner", "tracker", "sim_bridge"]);
        assert_eq!(s.scenario.file.as_deref(), Some("sim_bridge/scenarios/push_lateral_1p0.toml"));
        assert_eq!(s.processes[2].role.as_deref(), Some("planner"));
        assert!(s.post.iter().any(|p| p.bin == "record"));
        assert_eq!(s.summary["fell"], "sim_bridge.fell");
    }

    #[test]
    fn demo_stack_parses_with_defaults_filled_in() {
        let s = StackSpec::parse(DEMO_STACK).unwrap();
        assert_eq!(s.name, "demo");
        assert!(s.scenario.end_on_event);
        let by_name = |n: &str| s.processes.iter().find(|p| p.name == n).unwrap();
        assert_eq!(by_name("listener").restart, RestartPolicy::OnFailure);
        assert_eq!(by_name("talker").restart, RestartPolicy::Never);
        assert_eq!(by_name("talker").max_restarts, 3);
        assert!(s.post.iter().any(|p| p.bin == "record"));
    }

    #[test]
    fn placeholders_are_expanded() {
        let a = expand_args(&["--out".into(), "{out}/run.mcap".into(), "{prefix}".into(), "{root}/a".into()], "out/x", "p1");
        assert_eq!(&a[..3], &["--out", "out/x/run.mcap", "p1"]);
        assert!(a[3].ends_with("/a") && std::path::Path::new(&a[3]).parent().unwrap().join("Cargo.toml").is_file());
    }

    #[test]
    fn duplicate_names_and_unknown_keys_are_rejected() {
        let dup = "name='x'\n[[process]]\nname='a'\npackage='p'\nbin='b'\n[[process]]\nname='a'\npackage='p'\nbin='c'\n";
        assert!(StackSpec::parse(dup).unwrap_err().contains("twice"));
        let unknown = "name='x'\n[[process]]\nname='a'\npackage='p'\nbin='b'\nrestrat='always'\n";
        assert!(StackSpec::parse(unknown).unwrap_err().contains("restrat"));
        assert!(StackSpec::parse("name='x'\nprocess=[]\n").is_err());
        let orphan = "name='x'\n[[process]]\nname='a'\npackage='p'\nbin='b'\nalternative_to='nosuch'\n";
        assert!(StackSpec::parse(orphan).unwrap_err().contains("nosuch"));
    }

    #[test]
    fn alternatives_are_not_launched_and_every_shipped_stack_parses() {
        for (name, text) in SHIPPED_STACKS {
            StackSpec::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let s = StackSpec::parse(StackSpec::shipped("robot").unwrap()).unwrap();
        let launched: Vec<String> = s.launched().into_iter().map(|p| p.name).collect();
        assert!(launched.contains(&"planner".to_string()) && !launched.contains(&"planner_sway".to_string()), "{launched:?}");
    }
}
