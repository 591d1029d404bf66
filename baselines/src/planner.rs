//! A centroidal baseline as a planner: each `EstimatedState` in, the controller's tick at that
//! state, the tick encoded as a `Trajectory` ([`crate::encode`]). No IPC here: the process
//! ([`crate::process`]) and the tests drive it the same way.

use centroidal::gait::GaitSettings;
use centroidal::{Command, ControlError, Locomotion, PlannerKind, Settings};
use dynamics::chart::SdkChart;
use msgs::{EstimatedState, Trajectory, HEALTH_STALE_INPUT, MAX_KNOTS};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// The baseline's settings file (TOML, optional and partial; `--print-config` shows it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct PlannerConfig {
    /// The gait: the baseline's own timing (the scenario file only perturbs the plant).
    pub gait: GaitConfig,
    /// Knots per plan: knot 0 is the controller's command at the estimate, the rest cover ticks the
    /// tracker answers before the next plan (1 ..= 64).
    pub knots: usize,
    /// Knot spacing, ms (the leg control runs at 1 kHz in the controller, so 1 ms).
    pub knot_dt_ms: f64,
    /// Sensed contact overrides the schedule where they disagree (default: the Instant QP does,
    /// the Convex MPC follows the schedule, as in `centroidal::Settings::for_planner`).
    pub actual_contact: Option<bool>,
    /// Robot time of the gait's time 0, s: the gait clock is pinned to robot time, so the robot
    /// stands `gait.start-s` from then on and trots in the phase that time gives, whenever this
    /// planner answers its first estimate. Two planners with the same value agree on the phase,
    /// which is what a planner swapped in mid-walk needs (the feet in the air are the ones its
    /// schedule swings). Absent: the gait's time 0 is the first estimate answered.
    pub gait_start_s: Option<f64>,
}

/// Gait timing (see `centroidal::gait::GaitSettings`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct GaitConfig {
    /// Gait period, s.
    pub period_s: f64,
    /// Stance fraction of the period.
    pub duty: f64,
    /// Phase offsets per leg (FR, FL, RR, RL), fraction of the period.
    pub offsets: [f64; 4],
    /// Standing time before the first step, s after the first estimate.
    pub start_s: f64,
    /// Commanded forward speed, m/s.
    pub speed_mps: f64,
    /// Speed ramp after the start, m/s².
    pub accel_mps2: f64,
}

impl Default for GaitConfig {
    fn default() -> Self {
        let g = GaitSettings::default();
        Self { period_s: g.period_s, duty: g.duty, offsets: g.offsets, start_s: g.start_s, speed_mps: g.speed_mps, accel_mps2: g.accel_mps2 }
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self { gait: GaitConfig::default(), knots: 16, knot_dt_ms: 1.0, actual_contact: None, gait_start_s: None }
    }
}

/// A settings value out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A field out of its range.
    #[error("{0}")]
    Range(String),
    /// The controller could not be built.
    #[error("controller: {0}")]
    Controller(#[from] ControlError),
}

impl PlannerConfig {
    /// The controller settings for `kind`, or why these settings are unusable.
    pub fn settings(&self, kind: PlannerKind) -> Result<Settings, ConfigError> {
        let g = &self.gait;
        let bad = |s: &str| Err(ConfigError::Range(s.into()));
        if !(1..=MAX_KNOTS).contains(&self.knots) {
            return bad("knots must be 1..=64");
        }
        if !(self.knot_dt_ms.is_finite() && self.knot_dt_ms > 0.0 && self.knot_dt_ms <= 50.0) {
            return bad("knot-dt-ms must be in (0, 50]");
        }
        let finite = [g.period_s, g.duty, g.start_s, g.speed_mps, g.accel_mps2].iter().chain(&g.offsets).all(|x| x.is_finite());
        if !finite || g.period_s <= 0.05 || !(0.05..1.0).contains(&g.duty) || g.start_s < 0.0 || g.accel_mps2 <= 0.0 || g.speed_mps.abs() > 1.0 {
            return bad("gait: period-s > 0.05, duty in [0.05, 1), start-s >= 0, accel-mps2 > 0, |speed-mps| <= 1");
        }
        if self.gait_start_s.is_some_and(|t| !(t.is_finite() && t >= 0.0)) {
            return bad("gait-start-s must be a robot time >= 0 s");
        }
        let mut s = Settings::for_planner(kind);
        s.gait = GaitSettings { period_s: g.period_s, duty: g.duty, offsets: g.offsets, start_s: g.start_s, speed_mps: g.speed_mps, accel_mps2: g.accel_mps2 };
        if let Some(a) = self.actual_contact {
            s.actual_contact = a;
        }
        Ok(s)
    }
}

/// Why an estimate got no plan (the tracker then stands once the last plan runs out).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Skip {
    /// The estimator flags its input stale.
    #[error("estimate flagged stale input")]
    Stale,
    /// An entry is not finite (a validated sample never has one; checked again here).
    #[error("non-finite estimate")]
    NonFinite,
    /// Not newer than the last estimate answered.
    #[error("estimate not newer than the last one")]
    NotNewer,
}

/// Wall-clock facts of one solve, for the plan's header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolveTiming {
    /// `CLOCK_MONOTONIC` at the start, ns.
    pub start_ns: u64,
    /// Duration, ns.
    pub duration_ns: u64,
}

/// The baseline planner.
pub struct BaselinePlanner {
    /// The controller.
    pub loco: Locomotion,
    kind: PlannerKind,
    settings: Settings,
    chart: SdkChart,
    knots: usize,
    knot_dt_s: f64,
    /// The gait's time 0 in robot time, ns, when pinned (`gait-start-s`).
    pinned_origin_ns: Option<u64>,
    origin_ns: Option<u64>,
    last_t_ns: Option<u64>,
    q: DVector<f64>,
    v: DVector<f64>,
    trajectory_id: u64,
    /// Times the controller was restarted because robot time went backwards.
    pub restarts: u64,
}

impl BaselinePlanner {
    /// A planner of `kind` with `cfg`.
    pub fn new(kind: PlannerKind, cfg: &PlannerConfig) -> Result<Self, ConfigError> {
        let settings = cfg.settings(kind)?;
        let loco = Locomotion::new(settings)?;
        let chart = SdkChart::new(loco.motor_map());
        Ok(Self {
            loco,
            kind,
            settings,
            chart,
            knots: cfg.knots,
            knot_dt_s: cfg.knot_dt_ms * 1e-3,
            pinned_origin_ns: cfg.gait_start_s.map(|t| (t * 1e9).round() as u64),
            origin_ns: None,
            last_t_ns: None,
            q: DVector::zeros(robot::NQ),
            v: DVector::zeros(robot::NV),
            trajectory_id: 0,
            restarts: 0,
        })
    }

    /// Which controller runs.
    pub fn kind(&self) -> PlannerKind {
        self.kind
    }

    /// Controller time of an estimate at robot time `t_ns`, s: the gait's clock starts at
    /// `gait-start-s` when set (0 before it), else at the first estimate answered (the robot
    /// stands `start-s` from then on).
    pub fn controller_time_s(&self, t_ns: u64) -> f64 {
        t_ns.saturating_sub(self.origin_ns.unwrap_or(t_ns)) as f64 * 1e-9
    }

    /// The controller's tick at `est`: its command (kept for [`Self::fill`]).
    ///
    /// Robot time going backwards (a restarted simulator or a time reset) restarts the controller
    /// at that estimate: from standing, or with `gait-start-s` in the phase of that robot time.
    pub fn step(&mut self, est: &EstimatedState) -> Result<Command, Skip> {
        if est.has_health(HEALTH_STALE_INPUT) {
            return Err(Skip::Stale);
        }
        let (q, v) = est.to_qv();
        if !q.iter().chain(v.iter()).all(|x| x.is_finite()) {
            return Err(Skip::NonFinite);
        }
        let t_ns = est.robot_time_ns;
        match self.last_t_ns {
            Some(last) if t_ns < last => {
                // Cannot fail: the same settings built the running controller.
                if let Ok(l) = Locomotion::new(self.settings) {
                    self.loco = l;
                }
                self.origin_ns = self.pinned_origin_ns;
                self.restarts += 1;
            }
            Some(last) if t_ns == last => return Err(Skip::NotNewer),
            _ => {}
        }
        self.last_t_ns = Some(t_ns);
        self.origin_ns.get_or_insert(self.pinned_origin_ns.unwrap_or(t_ns));
        self.q.copy_from(&self.chart.q_to_model(&q));
        self.v.copy_from(&self.chart.v_to_model(&v));
        let t = self.controller_time_s(t_ns);
        Ok(self.loco.step(t, &self.q, &self.v, est.contact_mask))
    }

    /// Write the plan answering `est` (whose tick returned `cmd`) into `plan` in place (a zeroed
    /// shared-memory slot, or any Trajectory: every field the tracker reads is set).
    pub fn fill(&mut self, plan: &mut Trajectory, est: &EstimatedState, cmd: &Command, timing: SolveTiming) {
        let (q, v) = est.to_qv();
        self.trajectory_id += 1;
        plan.trajectory_id = self.trajectory_id;
        plan.t0_robot_ns = est.robot_time_ns;
        plan.knot_dt = self.knot_dt_s;
        plan.knot_count = self.knots as u32;
        plan.transition_count = 0;
        plan.planner_iteration = 0;
        plan.converged = 1;
        plan.final_plan = 1;
        plan.solve_start_ns = timing.start_ns;
        plan.solve_duration_ns = timing.duration_ns;
        plan.estimated_state_seq = est.header.seq;
        plan.cost = 0.0;
        crate::encode::fill_knots(&mut plan.knots[..self.knots], &self.loco, cmd, &q, &v, self.knot_dt_s);
    }
}
