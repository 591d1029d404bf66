//! One trial: what it is (its spec and id), and running it — the real processes, through
//! `launch --no-build --json <stack> --out-dir <trial dir> --scenario <trial scenario>`, with the
//! very stack file a user runs.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use crate::scenario::{perturbed_stand, write_scenario, ScenarioChanges};

/// The controllers of the paper's tables, each a stack file of `launch/stacks/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Controller {
    /// HiLQR MPC (the `planner` process).
    Hilqr,
    /// Convex MPC (the `convex_mpc` baseline).
    ConvexMpc,
    /// Instant QP (the `instant_qp` baseline).
    InstantQp,
}

impl Controller {
    /// All, in the paper's row order.
    pub const ALL: [Controller; 3] = [Controller::Hilqr, Controller::ConvexMpc, Controller::InstantQp];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Controller::Hilqr => "hilqr",
            Controller::ConvexMpc => "convex_mpc",
            Controller::InstantQp => "instant_qp",
        }
    }

    /// The paper's name.
    pub fn paper_name(self) -> &'static str {
        match self {
            Controller::Hilqr => "HiLQR MPC",
            Controller::ConvexMpc => "Convex MPC",
            Controller::InstantQp => "Instant QP",
        }
    }

    /// The stack file, relative to the checkout.
    pub fn stack(self) -> &'static str {
        match self {
            Controller::Hilqr => "launch/stacks/hilqr_walk.toml",
            Controller::ConvexMpc => "launch/stacks/convex_walk.toml",
            Controller::InstantQp => "launch/stacks/instant_qp_walk.toml",
        }
    }

    /// From the command-line name.
    pub fn parse(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| format!("unknown controller `{s}` (hilqr, convex_mpc, instant_qp)"))
    }
}

/// Which table a trial belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Table {
    /// Table II: lateral pushes while walking.
    Table2,
    /// Table III: motor block while walking.
    Table3,
}

impl Table {
    /// `table2` / `table3`.
    pub fn name(self) -> &'static str {
        match self {
            Table::Table2 => "table2",
            Table::Table3 => "table3",
        }
    }
}

/// The options every trial of a sweep shares; part of each trial's identity, so a finished trial
/// is reused only under the same options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialOptions {
    /// `lock-step` or `real-time`.
    pub clock: String,
    /// Ground friction μ (None: the scenario's).
    pub friction: Option<f64>,
    /// `[randomize] mass-scale` (None: no randomisation).
    pub mass_scale: Option<f64>,
    /// Input delay, ms.
    pub delay_ms: f64,
    /// Scenario length, s (None: the base scenario's, 10 s).
    pub duration_s: Option<f64>,
    /// Amplitude of the seeded initial joint perturbation, rad (0: the stand pose).
    pub joint_perturbation_rad: f64,
    /// `PROCESS.KEY=VALUE` overrides of the stack's settings (`launch --set`), in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sets: Vec<String>,
}

impl TrialOptions {
    /// A sweep's options with nothing varied: lock-step, the scenario's friction and mass, no
    /// delay, the base scenario's length, the stand pose, no settings overridden.
    pub fn lock_step() -> Self {
        Self { clock: "lock-step".into(), friction: None, mass_scale: None, delay_ms: 0.0, duration_s: None, joint_perturbation_rad: 0.0, sets: Vec::new() }
    }
}

/// One trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    /// Table II or III.
    pub table: Table,
    /// The controller.
    pub controller: Controller,
    /// Lateral push speed, m/s (Table II).
    pub push_mps: Option<f64>,
    /// Push time, robot s (Table II).
    pub push_at_s: Option<f64>,
    /// Motor block start, robot s (Table III).
    pub block_at_s: Option<f64>,
    /// Motor block length, ms (Table III).
    pub block_ms: Option<f64>,
    /// Sensor-noise seed (and the seed of the initial joint perturbation).
    pub seed: u64,
    /// The shared options.
    pub options: TrialOptions,
}

fn opt(x: Option<f64>) -> String {
    x.map(|v| v.to_string()).unwrap_or_else(|| "-".into())
}

impl TrialSpec {
    /// The trial's identity: every field, in a fixed order (f64 in Rust's shortest round-trip
    /// form, so equal values give equal ids on every machine).
    pub fn id(&self) -> String {
        let o = &self.options;
        format!(
            "{} {} push={} at={} block_at={} block_ms={} seed={} clock={} mu={} mass={} delay_ms={} duration={} qpert={}",
            self.table.name(),
            self.controller.name(),
            opt(self.push_mps),
            opt(self.push_at_s),
            opt(self.block_at_s),
            opt(self.block_ms),
            self.seed,
            o.clock,
            opt(o.friction),
            opt(o.mass_scale),
            o.delay_ms,
            opt(o.duration_s),
            o.joint_perturbation_rad
        ) + &o.sets.iter().map(|s| format!(" set={s}")).collect::<String>()
    }

    /// Directory name of the trial: readable head plus a hash of the whole id (two trials that
    /// differ only in an option get different directories).
    pub fn dir_name(&self) -> String {
        let mut head = format!("{}_s{}", self.controller.name(), self.seed);
        if let (Some(v), Some(t)) = (self.push_mps, self.push_at_s) {
            head = format!("{}_push{v}_at{t}_s{}", self.controller.name(), self.seed);
        }
        if let Some(b) = self.block_at_s {
            head = format!("{}_block{b}_s{}", self.controller.name(), self.seed);
        }
        format!("{head}_{:08x}", fnv1a32(self.id().as_bytes()))
    }

    /// What the trial's scenario changes in the walk.
    pub fn scenario_changes(&self) -> ScenarioChanges {
        let o = &self.options;
        ScenarioChanges {
            push: self.push_mps.zip(self.push_at_s).filter(|(v, _)| *v > 0.0),
            motor_block: self.block_at_s.zip(self.block_ms.map(|ms| ms * 1e-3)),
            friction: o.friction,
            mass_scale: o.mass_scale,
            input_delay_s: Some(o.delay_ms * 1e-3),
            seed: Some(self.seed),
            initial_joints: (o.joint_perturbation_rad > 0.0).then(|| perturbed_stand(self.seed, o.joint_perturbation_rad)),
            duration_s: o.duration_s,
        }
    }
}

/// FNV-1a, 32 bit.
pub fn fnv1a32(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5u32, |h, b| (h ^ u32::from(*b)).wrapping_mul(0x0100_0193))
}

/// What a finished trial measured (the launch summary's keys, via the stack's `[summary]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Fell at any time (`robot::fall`: trunk below 0.15 m, tilt over 0.8 rad, or trunk contact).
    pub fell: bool,
    /// Largest lateral deviation of the base from its start, m.
    pub max_lateral_dev_m: f64,
    /// Liftoffs plus touchdowns of the true feet after the push.
    pub contact_changes_after_push: u64,
    /// Forward speed over the judge's steady part (the last half of the run), m/s.
    pub mean_forward_speed_mps: f64,
    /// Robot time the judge's steady part starts, s.
    pub steady_from_s: Option<f64>,
    /// The trunk touched the ground (None: the bridge did not report it).
    pub body_hit_ground: Option<bool>,
    /// Robot time of the first trunk contact, s (None: none, or not reported).
    pub first_body_contact_s: Option<f64>,
    /// Not fallen at the scenario's end (the bridge's `success`; None: not reported).
    #[serde(default)]
    pub upright_at_end: Option<bool>,
    /// Largest |roll| or |pitch| of the run, rad (the bridge's `max_tilt_rad`).
    #[serde(default)]
    pub max_tilt_rad: Option<f64>,
    /// Lowest base height of the run, m (the bridge's `min_trunk_height_m`).
    #[serde(default)]
    pub min_trunk_height_m: Option<f64>,
    /// The launcher's outcome (`scenario_end` for a complete run).
    pub outcome: String,
    /// The launcher's `ok` (complete and no process failed).
    pub ok: bool,
    /// Ticks the bridge damped (its `damping_ticks`; None: not reported). A lock-step run has
    /// exactly one, the first; more mean its watchdog fired, which depends on wall time.
    #[serde(default)]
    pub damping_ticks: Option<u64>,
}

impl TrialResult {
    /// From the launcher's `--json` summary. A run that did not reach the scenario's end, or
    /// whose bridge reported no verdict, is no result (the trial is retried on resume).
    ///
    /// Each key is read where the stack's `[summary]` maps it (top level), else from the
    /// bridge's own summary (`summaries.sim_bridge.<key>`): the stacks name some keys differently
    /// (`hilqr_walk` has `contact_changes`) or not at all. A key neither has stays None (unknown).
    pub fn from_launch_summary(s: &serde_json::Value) -> Result<Self, String> {
        let outcome = s["outcome"].as_str().unwrap_or("?").to_string();
        if outcome != "scenario_end" {
            return Err(format!("the run ended with `{outcome}`, not at the scenario's end"));
        }
        let bridge = &s["summaries"]["sim_bridge"];
        let key = |top: &str, own: &str| if s[top].is_null() { bridge[own].clone() } else { s[top].clone() };
        let num = |k: &str| key(k, k).as_f64().ok_or_else(|| format!("the summary has no `{k}`"));
        Ok(Self {
            fell: key("fell", "fell").as_bool().ok_or("the summary has no `fell` (did sim_bridge report?)")?,
            max_lateral_dev_m: num("max_lateral_dev_m")?,
            contact_changes_after_push: key("contact_changes_after_push", "contact_changes_after_push").as_u64().unwrap_or(0),
            mean_forward_speed_mps: num("mean_forward_speed_mps")?,
            steady_from_s: key("steady_from_s", "steady_from_s").as_f64(),
            body_hit_ground: key("body_hit_ground", "body_hit_ground").as_bool(),
            first_body_contact_s: key("first_body_contact_s", "first_body_contact_s").as_f64(),
            upright_at_end: key("scenario_success", "success").as_bool(),
            max_tilt_rad: s["summaries"]["sim_bridge"]["max_tilt_rad"].as_f64(),
            min_trunk_height_m: s["summaries"]["sim_bridge"]["min_trunk_height_m"].as_f64(),
            outcome,
            ok: s["ok"].as_bool().unwrap_or(false),
            damping_ticks: bridge["damping_ticks"].as_u64(),
        })
    }

    /// Why this result of a lock-step run is not the run's own (None: it is). A lock-step
    /// verdict must not depend on the machine: damped ticks beyond the first mean the bridge's
    /// wall-clock watchdog fired (the stack was silent longer than its liveness timeout), and
    /// those ticks would differ on another machine or load. Such a trial is not stored, so a
    /// resumed sweep runs it again.
    pub fn load_dependence(&self) -> Option<String> {
        self.damping_ticks
            .filter(|&n| n > 1)
            .map(|n| format!("{n} damped ticks in a lock-step run (1 expected): the bridge's watchdog fired, so this result depends on the load"))
    }
}

/// A finished trial: one line of `trials.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// [`TrialSpec::id`].
    pub id: String,
    /// The trial.
    pub spec: TrialSpec,
    /// What it measured.
    pub result: TrialResult,
    /// Its directory (scenario, logs, recording, trace).
    pub dir: String,
    /// Wall time of the launch, s.
    pub wall_s: f64,
    /// The launcher's whole `--json` summary.
    pub launch: serde_json::Value,
}

/// Where the binaries and files a trial needs are.
#[derive(Debug, Clone)]
pub struct Paths {
    /// The checkout (stacks, scenarios, reference).
    pub root: PathBuf,
    /// Directory of `launch` and `record` (the one this binary runs from).
    pub bin_dir: PathBuf,
    /// Base scenario.
    pub base_scenario: PathBuf,
    /// Wall-clock limit of one launch, s.
    pub timeout_s: f64,
}

/// The `launch` command of a trial.
pub fn launch_command(spec: &TrialSpec, paths: &Paths, dir: &Path, scenario: &Path) -> Command {
    let mut cmd = Command::new(paths.bin_dir.join("launch"));
    cmd.arg("--no-build")
        .arg("--json")
        .arg(paths.root.join(spec.controller.stack()))
        .arg("--out-dir")
        .arg(dir)
        .arg("--scenario")
        .arg(scenario)
        .arg("--clock")
        .arg(&spec.options.clock)
        .arg("--timeout-s")
        .arg(paths.timeout_s.to_string());
    for s in &spec.options.sets {
        cmd.arg("--set").arg(s);
    }
    cmd
}

/// Runs one trial: writes its scenario, launches the stack, reads the summary, exports the base
/// trace for the plots. The trial directory is emptied first (a trial interrupted earlier
/// leaves a partial recording there).
pub fn run_trial(spec: &TrialSpec, paths: &Paths, dir: &Path) -> Result<TrialRow, String> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let base = std::fs::read_to_string(&paths.base_scenario).map_err(|e| format!("{}: {e}", paths.base_scenario.display()))?;
    let scenario = dir.join("trial_scenario.toml");
    std::fs::write(&scenario, write_scenario(&base, &spec.scenario_changes())?).map_err(|e| e.to_string())?;
    let stdout = std::fs::File::create(dir.join("launch.stdout")).map_err(|e| e.to_string())?;
    let stderr = std::fs::File::create(dir.join("launch.log")).map_err(|e| e.to_string())?;
    let start = Instant::now();
    let mut child = launch_command(spec, paths, dir, &scenario)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", paths.bin_dir.join("launch").display()))?;
    // Polled, so that a stop of the sweep reaches the stack (see `interrupt`).
    let mut told = false;
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if crate::interrupt::requested() && !told {
            crate::interrupt::terminate(&child);
            told = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let wall_s = start.elapsed().as_secs_f64();
    let out = std::fs::read_to_string(dir.join("launch.stdout")).unwrap_or_default();
    let summary: serde_json::Value = out
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok().filter(|v: &serde_json::Value| v.is_object()))
        .ok_or_else(|| format!("launch exited with {status} and printed no JSON summary (see {}/launch.log)", dir.display()))?;
    let result = TrialResult::from_launch_summary(&summary).map_err(|e| format!("{e} (see {}/launch.log)", dir.display()))?;
    if spec.options.clock == "lock-step" {
        if let Some(why) = result.load_dependence() {
            return Err(format!("{why}; not stored, rerun it (see {}/launch.log)", dir.display()));
        }
    }
    if let Err(e) = crate::trace::export_trace(&paths.bin_dir, dir, spec.push_at_s) {
        eprintln!("experiments: {}: no trace for the plots: {e}", dir.display());
    }
    Ok(TrialRow { id: spec.id(), spec: spec.clone(), result, dir: dir.display().to_string(), wall_s, launch: summary })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn options() -> TrialOptions {
        TrialOptions::lock_step()
    }

    pub(crate) fn push(c: Controller, v: f64, at: f64) -> TrialSpec {
        TrialSpec { table: Table::Table2, controller: c, push_mps: Some(v), push_at_s: Some(at), block_at_s: None, block_ms: None, seed: 4, options: options() }
    }

    #[test]
    fn ids_name_every_field_and_differ_when_any_does() {
        let a = push(Controller::ConvexMpc, 1.5, 0.801);
        assert_eq!(a.id(), "table2 convex_mpc push=1.5 at=0.801 block_at=- block_ms=- seed=4 clock=lock-step mu=- mass=- delay_ms=0 duration=- qpert=0");
        let variants = [
            TrialSpec { controller: Controller::InstantQp, ..a.clone() },
            TrialSpec { push_mps: Some(1.0), ..a.clone() },
            TrialSpec { push_at_s: Some(0.601), ..a.clone() },
            TrialSpec { seed: 5, ..a.clone() },
            TrialSpec { options: TrialOptions { clock: "real-time".into(), ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { friction: Some(0.6), ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { mass_scale: Some(0.1), ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { delay_ms: 10.0, ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { duration_s: Some(3.0), ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { joint_perturbation_rad: 0.02, ..options() }, ..a.clone() },
            TrialSpec { options: TrialOptions { sets: vec!["planner.real-time-iterations=2".into()], ..options() }, ..a.clone() },
            TrialSpec { table: Table::Table3, push_mps: None, push_at_s: None, block_at_s: Some(1.0), block_ms: Some(150.0), ..a.clone() },
        ];
        let mut ids: Vec<String> = variants.iter().map(|v| v.id()).chain([a.id()]).collect();
        let mut dirs: Vec<String> = variants.iter().map(|v| v.dir_name()).chain([a.dir_name()]).collect();
        ids.sort();
        ids.dedup();
        dirs.sort();
        dirs.dedup();
        assert_eq!((ids.len(), dirs.len()), (variants.len() + 1, variants.len() + 1));
        assert!(a.dir_name().starts_with("convex_mpc_push1.5_at0.801_s4_"), "{}", a.dir_name());
    }

    #[test]
    fn the_launch_command_is_the_users_stack_with_the_trials_scenario() {
        let paths = Paths { root: "/ws".into(), bin_dir: "/ws/target/release".into(), base_scenario: "/ws/s.toml".into(), timeout_s: 900.0 };
        let cmd = launch_command(&push(Controller::InstantQp, 1.0, 0.601), &paths, Path::new("/o/t"), Path::new("/o/t/trial_scenario.toml"));
        assert_eq!(cmd.get_program(), "/ws/target/release/launch");
        let args: Vec<String> = cmd.get_args().map(|a| a.to_string_lossy().into_owned()).collect();
        assert_eq!(
            args,
            [
                "--no-build",
                "--json",
                "/ws/launch/stacks/instant_qp_walk.toml",
                "--out-dir",
                "/o/t",
                "--scenario",
                "/o/t/trial_scenario.toml",
                "--clock",
                "lock-step",
                "--timeout-s",
                "900"
            ]
        );
        let mut spec = push(Controller::Hilqr, 1.0, 0.601);
        spec.options.sets = vec!["planner.real-time-iterations=2".into()];
        let args: Vec<String> =
            launch_command(&spec, &paths, Path::new("/o/t"), Path::new("/s.toml")).get_args().map(|a| a.to_string_lossy().into_owned()).collect();
        assert_eq!(args[args.len() - 2..], ["--set", "planner.real-time-iterations=2"]);
    }

    #[test]
    fn a_summary_is_a_result_only_at_the_scenarios_end_and_a_missing_contact_key_stays_unknown() {
        let mut s = serde_json::json!({"outcome": "scenario_end", "ok": true, "fell": false, "max_lateral_dev_m": 0.2,
            "contact_changes_after_push": 12, "mean_forward_speed_mps": 0.19, "steady_from_s": 5.001, "body_hit_ground": null});
        let r = TrialResult::from_launch_summary(&s).unwrap();
        assert_eq!((r.fell, r.contact_changes_after_push, r.body_hit_ground), (false, 12, None));
        assert_eq!((r.upright_at_end, r.max_tilt_rad), (None, None));
        s["scenario_success"] = false.into();
        s["summaries"] = serde_json::json!({"sim_bridge": {"max_tilt_rad": 3.1, "min_trunk_height_m": -0.2}});
        let r = TrialResult::from_launch_summary(&s).unwrap();
        assert_eq!((r.upright_at_end, r.max_tilt_rad, r.min_trunk_height_m), (Some(false), Some(3.1), Some(-0.2)));
        s["body_hit_ground"] = true.into();
        s["first_body_contact_s"] = 1.2.into();
        let r = TrialResult::from_launch_summary(&s).unwrap();
        assert_eq!((r.body_hit_ground, r.first_body_contact_s), (Some(true), Some(1.2)));
        // A stack that maps a key under another name, or not at all: the bridge's own summary.
        let hilqr_like = serde_json::json!({"outcome": "scenario_end", "ok": true, "fell": false, "max_lateral_dev_m": 0.3,
            "mean_forward_speed_mps": 0.2, "contact_changes": 40,
            "summaries": {"sim_bridge": {"contact_changes_after_push": 40, "body_hit_ground": false, "success": true}}});
        let r = TrialResult::from_launch_summary(&hilqr_like).unwrap();
        assert_eq!((r.contact_changes_after_push, r.body_hit_ground, r.upright_at_end), (40, Some(false), Some(true)));
        s["outcome"] = "timeout".into();
        assert!(TrialResult::from_launch_summary(&s).unwrap_err().contains("timeout"));
        s["outcome"] = "scenario_end".into();
        // The first tick is always damped; a second means the watchdog fired.
        s["summaries"]["sim_bridge"]["damping_ticks"] = 1.into();
        assert_eq!(TrialResult::from_launch_summary(&s).unwrap().load_dependence(), None);
        s["summaries"]["sim_bridge"]["damping_ticks"] = 3.into();
        assert!(TrialResult::from_launch_summary(&s).unwrap().load_dependence().unwrap().contains("3 damped ticks"));
        s["outcome"] = "scenario_end".into();
        s["fell"] = serde_json::Value::Null;
        assert!(TrialResult::from_launch_summary(&s).is_err());
    }
}
