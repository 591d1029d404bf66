//! HiLQR MPC on a target — the stand, or a recorded gait (paper IV-B, IV-D): receding-horizon
//! solves from measured states at arbitrary robot times, warm-started from the previous
//! solution.
//!
//! Per [`Mpc::solve`] at robot time t from (x, mode):
//! - **warm start**: the previous solution is shifted by the knots elapsed, k = round((t − t_prev)/Δ)
//!   (its buffers and gains rotated in place), and the k freed tail knots are filled from the
//!   target with the target's gain schedule; the plan's knot 0 is put at t itself — in real time
//!   the state's time is not a knot time, so the shifted policy is resampled to the nearest knot
//!   (at most Δ/2 of timing error in its feedforward, while its feedback acts from the measured
//!   state). A jump backwards, or past the horizon, restarts from the target;
//! - the α = 0 rollout of the shifted policy from x and the target with its gain schedule
//!   (computed once, at construction) compete as the first iterate (`Solver::solve_warm`), and
//!   the target stays a candidate of every line search;
//! - iterations until convergence, the iteration cap, the wall-clock budget (0.25 s by default,
//!   IV-D) or cancellation, whichever comes first.
//!
//! The stand target is the same at every knot, so its time index plays no role. A gait target
//! maps t to its own knots ([`TrackingProblem::offset_at`]: knot 0 at the first solve's t, as
//! the baselines start their gait clock at their first estimate, or at a robot time pinned by
//! [`TrackingProblem::pin_origin`], which a planner swapped in mid-walk needs to plan in the
//! phase of the robot's feet), and the horizon is moved
//! there before the shift: the cost, the freed tail and the target candidate all follow the
//! gait's clock, while the shifted solution keeps its own contact timing (the hybrid cost
//! update compares an early or late touchdown with the target's extensions, IV-A).

use crate::gait::Gait;
use crate::problem::{ProblemError, ProblemSettings, TrackingProblem};
use crate::start::{Settled, StartProjector};
use crate::system::A1;
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::solver::SolveReport;
use hilqr::SolverError;
use std::sync::Arc;
use std::time::Duration;

/// MPC settings on top of the problem's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcSettings {
    /// The problem (horizon, Δ, substeps, weights, iterations per solve, ...).
    pub problem: ProblemSettings,
    /// Wall-clock budget of one solve (`None`: iteration cap only, what a deterministic
    /// lock-step run needs). Default 0.25 s (IV-D).
    pub budget: Option<Duration>,
    /// Put the stance feet of each start state on the ground and at rest first
    /// ([`StartProjector`]). Default true.
    pub settle_start: bool,
    /// Plan from a predicted state this many knots ahead (0: from the state itself, the
    /// paper's). A warm-started solve first rolls the shifted previous plan out from the state
    /// for `lead_knots`·Δ ([`hilqr::Solver::predict`]: what the robot does meanwhile if it
    /// follows that plan) and plans from there, so that a plan published after a solve of
    /// about that long starts where and when the robot is, not behind it. Real time only: a
    /// lock-step gate needs plans that start at its state.
    pub lead_knots: usize,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self { problem: ProblemSettings::default(), budget: Some(Duration::from_millis(250)), settle_start: true, lead_knots: 0 }
    }
}

/// The receding-horizon controller.
pub struct Mpc {
    /// The problem (solver, stand, target).
    pub problem: TrackingProblem,
    settings: MpcSettings,
    last_t: Option<f64>,
    warm_starts: u64,
    cold_starts: u64,
    start: StartProjector,
    settled: Settled,
    last_start: f64,
}

impl Mpc {
    /// On the stand target; builds the problem and the target's gain schedule once.
    pub fn new(a1: &A1, settings: MpcSettings, pool: Option<Arc<rayon::ThreadPool>>) -> Result<Self, ProblemError> {
        Ok(Self::with_problem(a1, settings, TrackingProblem::stand(a1, &settings.problem, pool)?))
    }

    /// On a recorded gait (issue 17); its gain schedule is computed once, here.
    pub fn gait(a1: &A1, settings: MpcSettings, gait: &Gait, pool: Option<Arc<rayon::ThreadPool>>) -> Result<Self, ProblemError> {
        Ok(Self::with_problem(a1, settings, TrackingProblem::gait(a1, &settings.problem, gait, pool)?))
    }

    fn with_problem(a1: &A1, settings: MpcSettings, mut problem: TrackingProblem) -> Self {
        problem.solver.settings.time_budget = settings.budget;
        Self { problem, settings, last_t: None, warm_starts: 0, cold_starts: 0, start: StartProjector::new(a1), settled: Settled::default(), last_start: 0.0 }
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// Solves the horizon that starts at robot time `t` (s) from (x, mode); see the module docs.
    pub fn solve(&mut self, t: f64, x: &State, mode: StanceSet) -> Result<SolveReport<StanceSet>, SolverError> {
        let settled;
        let x = if self.settings.settle_start {
            (settled, self.settled) = self.start.settle(x, mode).map_err(|_| SolverError::NonFinite)?;
            &settled
        } else {
            x
        };
        let dt = self.settings.problem.dt;
        let n = self.settings.problem.horizon;
        let elapsed = self.warm_shift(t);
        let offset = self.problem.offset_at(t);
        let report = match elapsed {
            Some(k) => {
                self.problem.solver.shift_horizon(k);
                self.problem.solver.trajectory_mut().t0 = t;
                self.problem.set_offset(offset);
                self.problem.fill_tail(n - k);
                self.warm_starts += 1;
                let lead = self.settings.lead_knots;
                let predicted = if lead > 0 { self.problem.solver.predict(x, mode, lead) } else { None };
                match predicted {
                    Some((xp, mp)) => {
                        let tp = t + lead as f64 * dt;
                        self.problem.solver.shift_horizon(lead);
                        self.problem.solver.trajectory_mut().t0 = tp;
                        let offset = self.problem.offset_at(tp);
                        self.problem.set_offset(offset);
                        self.problem.fill_tail(n - lead);
                        self.last_start = tp;
                        self.problem.solver.solve_warm(&xp, mp)
                    }
                    None => {
                        self.last_start = t;
                        self.problem.solver.solve_warm(x, mode)
                    }
                }
            }
            None => {
                self.cold_starts += 1;
                self.last_start = t;
                // The rollouts stamp events on the iterate's clock: start it at t.
                self.problem.solver.trajectory_mut().t0 = t;
                self.problem.set_offset(offset);
                self.problem.solve(x, mode)
            }
        };
        if report.is_ok() {
            self.last_t = Some(self.last_start);
        }
        report
    }

    /// Knots the previous solution is shifted by for a solve at `t`, when it warm-starts (the
    /// shift plus the lead fit in the horizon); None: a cold start from the target.
    fn warm_shift(&self, t: f64) -> Option<usize> {
        let (dt, n) = (self.settings.problem.dt, self.settings.problem.horizon);
        let k = ((t - self.last_t?) / dt).round();
        (k >= 0.0 && (k as usize) + self.settings.lead_knots < n).then_some(k as usize)
    }

    /// Whether a solve at `t` plans from a predicted state `lead_knots` ahead (warm and
    /// leading; the prediction itself may still fail, see [`Mpc::last_start`]).
    pub fn leads_at(&self, t: f64) -> bool {
        self.settings.lead_knots > 0 && self.warm_shift(t).is_some()
    }

    /// Robot time, s, of the last solve's knot 0: its state's time, or that plus the lead.
    pub fn last_start(&self) -> f64 {
        self.last_start
    }

    /// Forgets the previous solution: the next solve starts from the target.
    pub fn reset(&mut self) {
        self.last_t = None;
    }

    /// What settling changed in the last solve's start state.
    pub fn last_settled(&self) -> Settled {
        self.settled
    }

    /// (warm starts, cold starts) so far.
    pub fn starts(&self) -> (u64, u64) {
        (self.warm_starts, self.cold_starts)
    }
}
