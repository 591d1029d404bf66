//! The planner's settings file (TOML, optional and partial; `--print-config` shows it).
//!
//! Two clocks, as in `sim_bridge`:
//! - **lock-step** (the simulator waits at every gate for a final plan that answers its state):
//!   a solve starts only from an estimate on the gate grid (`solve-grid-ms`, the knot Δ), so
//!   every gate costs one solve, and a solve ends on the iteration cap alone — no wall-clock
//!   budget, no cancellation — so a run is the same on a loaded and an idle machine;
//! - **real time**: every solve starts from the newest estimate, ends on the 0.25 s budget
//!   (IV-D) or the iteration cap, publishes each improved iterate at once, and is cancelled
//!   when the robot's contact mask changes under it (the replan trigger).

use serde::{Deserialize, Serialize};

/// The clock the stack runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Clock {
    /// Deterministic: solves on the gate grid, iteration cap only.
    LockStep,
    /// Wall clock: newest state, budget, intermediate iterates, cancellation.
    RealTime,
}

/// Settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct PlannerConfig {
    /// Knot intervals of the horizon (≤ 64, the message's knots). Default 50 (0.5 s).
    pub horizon: usize,
    /// Knot interval Δ, ms. Default 10.
    pub knot_ms: f64,
    /// Simulator substeps per knot in the line search's rollouts. Default 10 (1 ms, the plant's).
    pub substeps: usize,
    /// Step sizes of the parallel line search. Default 12 (the paper's).
    pub step_sizes: usize,
    /// Step sizes in the line search's first batch (`planner::ProblemSettings::first_batch`;
    /// the rest only when none is accepted). Default 0: all at once (IV-B).
    pub first_batch: usize,
    /// Abandon line-search rollouts that can no longer be accepted
    /// (`planner::ProblemSettings::early_stop`; the plans are the same bits). Default true.
    pub early_stop: bool,
    /// Roll out α = 0 in every line search (`planner::ProblemSettings::zero_step`). Default true.
    pub zero_step: bool,
    /// Roll the target candidate out once per solve (`planner::ProblemSettings::reuse_reference_rollout`;
    /// the same plans). Default true.
    pub reuse_reference_rollout: bool,
    /// End a solve at its first line search that accepts nothing
    /// (`planner::ProblemSettings::stop_on_rejection`). Default false.
    pub stop_on_rejection: bool,
    /// Iterations per solve in lock-step (where there is no budget). Default 4: about what
    /// the 0.25 s budget allows in real time on this machine (44-74 ms per iteration).
    pub lock_step_iterations: usize,
    /// Iteration cap per solve in real time. Default 30.
    pub real_time_iterations: usize,
    /// Wall-clock budget of a real-time solve, ms. Default 250 (IV-D).
    pub budget_ms: f64,
    /// Real time: substeps per knot of the rollouts instead of `substeps` (absent: the same).
    /// The paper lightens its real-time solves — "reducing the number of robots running in
    /// parallel in the rollouts and forward passes" (VI) — where lock-step keeps the set-up
    /// whose results do not depend on computation time.
    pub real_time_substeps: Option<usize>,
    /// Real time: step sizes in the line search's first batch instead of `first-batch`.
    pub real_time_first_batch: Option<usize>,
    /// Real time: whether to roll out α = 0 instead of `zero-step`.
    pub real_time_zero_step: Option<bool>,
    /// Real time: plan from the state predicted this far ahead (rounded to knots) by rolling the
    /// previous plan out from the estimate (`planner::MpcSettings::lead_knots`), so that a plan
    /// that takes about this long to solve starts where the robot is when it arrives; the
    /// tracker follows the previous plan until its start. A solve then waits for an estimate at
    /// or after the last plan's start. Default 0 (the paper's: plan from the estimate).
    pub real_time_lead_ms: f64,
    /// Lock-step: solve only from estimates whose robot time is a multiple of this (the bridge's
    /// gate period). Default 10.
    pub solve_grid_ms: f64,
    /// Real time: publish every improved iterate (intermediate plans). Default true.
    pub publish_intermediate: bool,
    /// Real time: cancel a solve when the estimated contact mask changes. Default true.
    pub cancel_on_contact_change: bool,
    /// Put the stance feet of each start state on the ground and at rest before solving
    /// (`planner::StartProjector`: an estimate's errors otherwise start the rollouts with
    /// spurious contact events in knot 0). Default true.
    pub settle_start: bool,
    /// Threads of the planner's own rayon pool (line search, linearisation). Default 2.
    pub threads: usize,
    /// Cores the pool's threads are pinned to, round robin (empty: not pinned). The 1 kHz
    /// processes keep theirs.
    pub cores: Vec<usize>,
    /// Estimates older than this (wall clock, from the estimator's stamp to receipt) are not
    /// planned from in real time, ms. Default 50.
    pub max_estimate_age_ms: f64,
    /// A recorded gait to track (a `gait_reference` file, e.g.
    /// `gait_reference/refs/trot_0p2.json`; relative paths from the working directory). Its
    /// knot 0 is put at the first estimate planned from. Absent: the stand target.
    pub gait_reference: Option<std::path::PathBuf>,
    /// Robot time, s, of the recorded gait's knot 0: the gait clock pinned to robot time, so a
    /// planner that starts mid-walk (swapped in) plans from the gait's knot of its first state's
    /// time, in the phase of the feet the robot has in the air; the baselines' `gait-start-s`
    /// with the same value trots in the same phase (the recording's knot 0 is their first tick).
    /// Absent: knot 0 at the first estimate planned from.
    pub gait_start_s: Option<f64>,
    /// Objective weights (default [`PlannerConfig::closed_loop_weights`]). A `[weights]` table
    /// in a file starts from `planner::A1Weights`' defaults for the keys it omits, so give
    /// `position-xy` there too.
    pub weights: planner::A1Weights,
    /// Whether the backward pass's model lets stance feet slide (`planner::FootSlip`:
    /// `sticking`, `free`, `along-friction`, `coulomb`). Default `planner::ProblemSettings`'.
    pub foot_slip: planner::FootSlip,
}

impl PlannerConfig {
    /// The objective weights in the loop: the offline problem's ([`planner::A1Weights`]) with
    /// the base position x, y weighted 300 instead of 100. Chosen from a sweep of 100 / 300 /
    /// 1000 on the main job (lock-step, lateral pushes 0.5 / 1.0 / 1.5 m/s, 2026-12-21): at
    /// 100 the robot falls at 1.5 m/s, at 300 and 1000 it does not; 1000 deviates less but
    /// had the longer solve-time tail and no better real-time record (README, "The main job").
    pub fn closed_loop_weights() -> planner::A1Weights {
        planner::A1Weights { position_xy: 300.0, ..planner::A1Weights::default() }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        let p = planner::ProblemSettings::default();
        Self {
            horizon: p.horizon,
            knot_ms: p.dt * 1e3,
            substeps: p.substeps,
            step_sizes: p.step_sizes,
            first_batch: p.first_batch,
            early_stop: p.early_stop,
            zero_step: p.zero_step,
            reuse_reference_rollout: p.reuse_reference_rollout,
            stop_on_rejection: p.stop_on_rejection,
            lock_step_iterations: 4,
            real_time_iterations: p.max_iterations,
            budget_ms: 250.0,
            real_time_substeps: None,
            real_time_first_batch: None,
            real_time_zero_step: None,
            real_time_lead_ms: 0.0,
            solve_grid_ms: 10.0,
            publish_intermediate: true,
            cancel_on_contact_change: true,
            settle_start: true,
            threads: 2,
            cores: Vec::new(),
            max_estimate_age_ms: 50.0,
            gait_reference: None,
            gait_start_s: None,
            weights: Self::closed_loop_weights(),
            foot_slip: p.foot_slip,
        }
    }
}

/// A setting that cannot work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

impl PlannerConfig {
    /// Checks the settings and builds the MPC's for `clock`.
    pub fn mpc_settings(&self, clock: Clock) -> Result<planner::MpcSettings, ConfigError> {
        let bad = |s: String| Err(ConfigError(s));
        if self.horizon == 0 || self.horizon > msgs::MAX_KNOTS {
            return bad(format!("horizon = {} (1 ..= {})", self.horizon, msgs::MAX_KNOTS));
        }
        if !(self.knot_ms.is_finite() && self.knot_ms > 0.0 && self.knot_ms <= 100.0) {
            return bad(format!("knot-ms = {} (0 < Δ ≤ 100)", self.knot_ms));
        }
        if self.substeps == 0 || self.real_time_substeps == Some(0) || self.step_sizes == 0 || self.threads == 0 {
            return bad("substeps, step-sizes and threads must be positive".into());
        }
        if !(self.solve_grid_ms.is_finite() && self.solve_grid_ms >= 0.0) || !(self.budget_ms.is_finite() && self.budget_ms > 0.0) {
            return bad(format!("solve-grid-ms = {}, budget-ms = {}", self.solve_grid_ms, self.budget_ms));
        }
        if !(self.real_time_lead_ms.is_finite() && self.real_time_lead_ms >= 0.0 && self.real_time_lead_ms < self.horizon as f64 * self.knot_ms) {
            return bad(format!("real-time-lead-ms = {} (0 ≤ lead < the horizon)", self.real_time_lead_ms));
        }
        if self.gait_start_s.is_some_and(|t| !(t.is_finite() && t >= 0.0)) {
            return bad(format!("gait-start-s = {:?} (a robot time ≥ 0 s)", self.gait_start_s));
        }
        let mut problem = planner::ProblemSettings {
            horizon: self.horizon,
            dt: self.knot_ms * 1e-3,
            substeps: self.substeps,
            step_sizes: self.step_sizes,
            first_batch: self.first_batch,
            early_stop: self.early_stop,
            zero_step: self.zero_step,
            reuse_reference_rollout: self.reuse_reference_rollout,
            stop_on_rejection: self.stop_on_rejection,
            weights: self.weights,
            foot_slip: self.foot_slip,
            ..planner::ProblemSettings::default()
        };
        let (budget, lead_knots) = match clock {
            Clock::LockStep => {
                problem.max_iterations = self.lock_step_iterations;
                (None, 0)
            }
            Clock::RealTime => {
                problem.max_iterations = self.real_time_iterations;
                problem.substeps = self.real_time_substeps.unwrap_or(self.substeps);
                problem.first_batch = self.real_time_first_batch.unwrap_or(self.first_batch);
                problem.zero_step = self.real_time_zero_step.unwrap_or(self.zero_step);
                (Some(std::time::Duration::from_secs_f64(self.budget_ms * 1e-3)), (self.real_time_lead_ms / self.knot_ms).round() as usize)
            }
        };
        Ok(planner::MpcSettings { problem, budget, settle_start: self.settle_start, lead_knots })
    }

    /// Lock-step: whether an estimate at robot time `t_ns` starts a solve.
    pub fn on_grid(&self, t_ns: u64) -> bool {
        let grid = (self.solve_grid_ms * 1e6).round() as u64;
        grid == 0 || t_ns % grid == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lock_step_has_no_budget_and_real_time_has_the_papers_cutoff() {
        let c = PlannerConfig::default();
        let l = c.mpc_settings(Clock::LockStep).unwrap();
        let r = c.mpc_settings(Clock::RealTime).unwrap();
        assert_eq!(l.budget, None);
        assert_eq!(l.problem.max_iterations, 4);
        assert_eq!(r.budget, Some(std::time::Duration::from_millis(250)));
        assert_eq!(r.problem.max_iterations, 30);
    }

    #[test]
    fn the_real_time_overrides_change_the_real_time_solves_only() {
        let c = PlannerConfig { real_time_substeps: Some(5), real_time_first_batch: Some(2), real_time_zero_step: Some(false), ..PlannerConfig::default() };
        let (d, l, r) = (
            PlannerConfig::default().mpc_settings(Clock::LockStep).unwrap(),
            c.mpc_settings(Clock::LockStep).unwrap(),
            c.mpc_settings(Clock::RealTime).unwrap(),
        );
        assert_eq!(l, d);
        assert_eq!((r.problem.substeps, r.problem.first_batch, r.problem.zero_step), (5, 2, false));
        let unset = PlannerConfig::default().mpc_settings(Clock::RealTime).unwrap();
        assert_eq!((unset.problem.substeps, unset.problem.first_batch, unset.problem.zero_step), (10, 0, true));
        let file: PlannerConfig = toml::from_str("real-time-substeps = 5\nreal-time-first-batch = 2\nreal-time-zero-step = false").unwrap();
        assert_eq!(file, c);
        assert!(PlannerConfig { real_time_substeps: Some(0), ..PlannerConfig::default() }.mpc_settings(Clock::RealTime).is_err());
    }

    #[test]
    fn the_grid_admits_gate_states_only() {
        let c = PlannerConfig::default();
        assert!(c.on_grid(2_000_000_000));
        assert!(c.on_grid(2_010_000_000));
        assert!(!c.on_grid(2_001_000_000));
    }

    #[test]
    fn impossible_settings_are_refused() {
        for f in [
            |c: &mut PlannerConfig| c.horizon = 65,
            |c: &mut PlannerConfig| c.knot_ms = f64::NAN,
            |c: &mut PlannerConfig| c.threads = 0,
            |c: &mut PlannerConfig| c.gait_start_s = Some(-1.0),
        ] {
            let mut c = PlannerConfig::default();
            f(&mut c);
            assert!(c.mpc_settings(Clock::RealTime).is_err());
        }
    }
}
