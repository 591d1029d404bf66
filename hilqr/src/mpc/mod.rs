//! HiLQR MPC (paper Sec. IV): Hybrid iLQR as a receding-horizon tracking controller.
//!
//! * [`HybridReference`] — the target with its hybrid extensions, precomputed once (IV-A);
//! * [`TrackingCost`] — eq. 34-35 (with the erratum (u − û)ᵀR(u − û)), time-varying Q_i and
//!   R_i, a terminal cost, manifold differences, and the switchable event-driven hybrid cost
//!   update;
//! * [`Mpc`] — the controller: the target's gain schedule is computed once (one backward pass
//!   of the tracking problem along the target itself, IV-B); every [`Mpc::solve`] shifts the
//!   previous solution by the knots elapsed (buffers rotated, nothing rebuilt), fills the new
//!   tail from the target, rolls out both the shifted solution's feedback policy and the
//!   target's gain schedule from the new state, keeps the cheaper, and iterates with the
//!   parallel line search (the target with its gains and α = 0 always among the candidates)
//!   under a wall-clock budget (0.25 s by default, IV-D);
//! * [`ReplanTrigger`] — when a new state sample should cancel the solve in progress.
//!
//! ```
//! use hilqr::mpc::{Mpc, MpcSettings, TrackingWeights};
//! use hilqr::systems::ball_mpc::{vi_a_reference, vi_a_weights};
//! use hilqr::systems::{BallMode, BouncingBall};
//! use nalgebra::Vector2;
//!
//! let reference = vi_a_reference()?; // 4 m → 2.5 m at rest in 1 s, one bounce
//! let mut settings = MpcSettings::new(100);
//! settings.solver.time_budget = None;
//! let mut mpc = Mpc::new(BouncingBall::default(), reference, vi_a_weights(), settings)?;
//! // A perturbed start: 0.5 m too high. Solve at knot 0 and apply the first input.
//! let report = mpc.solve(0, &Vector2::new(4.5, 0.0), BallMode::Falling)?;
//! assert_eq!(report.status, hilqr::SolveStatus::Converged);
//! assert!(mpc.first_input()[0] < 0.0); // pushes the ball down toward the target
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod reference;
pub mod tracking;
pub mod trigger;

pub use reference::{HybridReference, ReferenceError};
pub use tracking::{TrackingCost, TrackingWeights};
pub use trigger::ReplanTrigger;

use crate::rollout::{BatchRollout, EventDrivenRollout};
use crate::solver::backward::Gains;
use crate::solver::settings::{LineSearchSettings, SolverSettings};
use crate::solver::{SolveReport, Solver, SolverError};
use crate::system::{HybridSystem, Input, State};
use std::sync::Arc;
use std::time::Duration;

/// MPC settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MpcSettings {
    /// Horizon N (knots of the target's Δ).
    pub horizon: usize,
    /// The event-driven hybrid cost update (IV-A). Default on.
    pub hybrid_update: bool,
    /// Longest timing error (s) the hybrid cost update bridges with an extension (see
    /// [`HybridReference::target`]). Default 0.1 s.
    pub max_extension: f64,
    /// Roll the target with its precomputed gains out as a candidate (warm start and every
    /// parallel line search). Default on.
    pub reference_candidate: bool,
    /// Solver settings. Defaults: |δJ| ≤ 1e-4 (VI-A), 100 iterations, budget 0.25 s (IV-D),
    /// parallel line search over 12 step sizes + α = 0 + the reference.
    pub solver: SolverSettings,
}

impl MpcSettings {
    /// Defaults for a horizon of `horizon` knots.
    pub fn new(horizon: usize) -> Self {
        Self {
            horizon,
            hybrid_update: true,
            max_extension: 0.1,
            reference_candidate: true,
            solver: SolverSettings {
                convergence_tol: 1e-4,
                max_iterations: 100,
                time_budget: Some(Duration::from_millis(250)),
                line_search: LineSearchSettings::parallel(12),
                max_segments: 16,
                ..SolverSettings::default()
            },
        }
    }
}

/// Misuse of the MPC (checked at construction or per call).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// The underlying solver rejected the problem.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The target cannot be used.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
    /// Horizon 0 or a target shorter than one step.
    #[error("invalid MPC horizon {horizon} for a target of {steps} steps")]
    Horizon {
        /// Horizon.
        horizon: usize,
        /// Target steps.
        steps: usize,
    },
}

/// The receding-horizon controller (see the module docs).
pub struct Mpc<S, const NX: usize, const NDX: usize, const NU: usize, R = EventDrivenRollout>
where
    S: HybridSystem<NX, NDX, NU>,
    R: BatchRollout<S::Mode, NX, NDX, NU>,
{
    solver: Solver<S, TrackingCost<S, NX, NDX, NU>, NX, NDX, NU, R>,
    reference: Arc<HybridReference<S::Mode, NX, NU>>,
    reference_gains: Gains<NDX, NU>,
    settings: MpcSettings,
    last_knot: Option<usize>,
}

impl<S, const NX: usize, const NDX: usize, const NU: usize> Mpc<S, NX, NDX, NU, EventDrivenRollout>
where
    S: HybridSystem<NX, NDX, NU> + Clone + Sync,
{
    /// An MPC over the event-driven integrator.
    pub fn new(system: S, reference: HybridReference<S::Mode, NX, NU>, weights: TrackingWeights<NDX, NU>, settings: MpcSettings) -> Result<Self, MpcError> {
        Self::with_rollout(system, reference, weights, settings, EventDrivenRollout)
    }
}

impl<S, const NX: usize, const NDX: usize, const NU: usize, R> Mpc<S, NX, NDX, NU, R>
where
    S: HybridSystem<NX, NDX, NU> + Clone + Sync,
    R: BatchRollout<S::Mode, NX, NDX, NU>,
{
    /// An MPC whose line-search rollouts go through `rollout`. Computes the target's gain
    /// schedule once (one backward pass of the tracking problem along the whole target).
    pub fn with_rollout(
        system: S,
        reference: HybridReference<S::Mode, NX, NU>,
        weights: TrackingWeights<NDX, NU>,
        settings: MpcSettings,
        rollout: R,
    ) -> Result<Self, MpcError> {
        let steps = reference.steps();
        if settings.horizon == 0 || steps == 0 || weights.q.is_empty() || weights.r.is_empty() {
            return Err(MpcError::Horizon { horizon: settings.horizon, steps });
        }
        let reference = Arc::new(reference);
        let target = reference.trajectory();
        let cost = |horizon| TrackingCost {
            system: system.clone(),
            reference: Arc::clone(&reference),
            weights: weights.clone(),
            offset: 0,
            horizon,
            hybrid_update: settings.hybrid_update,
            max_extension: settings.max_extension,
            input_weights: Vec::new(),
        };
        // IV-B: the target's gain schedule, once.
        let gain_settings = SolverSettings { line_search: LineSearchSettings::default(), time_budget: None, max_segments: settings.solver.max_segments.max(target.transition_count() + 2), ..settings.solver };
        let mut full = Solver::new(system.clone(), cost(steps), gain_settings, target.t0, target.dt, steps, target.modes[0])?;
        *full.trajectory_mut() = target.clone();
        full.compute_gains()?;
        let reference_gains = full.gains().clone();
        drop(full);
        let horizon_cost = cost(settings.horizon);
        let solver = Solver::with_rollout(system, horizon_cost, settings.solver, target.t0, target.dt, settings.horizon, target.modes[0], rollout)?;
        Ok(Self { solver, reference, reference_gains, settings, last_knot: None })
    }

    /// Solves the horizon that starts at target knot `knot` from the measured (x, mode).
    ///
    /// Consecutive calls shift the previous solution by the knots elapsed (a call for the same
    /// knot re-solves from the new state without shifting; a jump backwards or past the
    /// horizon restarts from the target). The solve ends converged, at the iteration cap, at
    /// the budget or on cancellation, always with its best iterate.
    pub fn solve(&mut self, knot: usize, x: &State<NX>, mode: S::Mode) -> Result<SolveReport<S::Mode>, MpcError> {
        let n = self.settings.horizon;
        match self.last_knot {
            Some(p) if knot == p => {}
            Some(p) if knot > p && knot - p < n => {
                let k = knot - p;
                self.solver.shift_horizon(k);
                self.fill_from_target(knot, n - k);
            }
            _ => self.fill_from_target(knot, 0),
        }
        self.fill_reference_candidate(knot);
        self.solver.cost.offset = knot;
        let target = self.reference.trajectory();
        self.solver.trajectory_mut().t0 = target.t0 + knot as f64 * target.dt;
        self.last_knot = Some(knot);
        Ok(self.solver.solve_warm(x, mode)?)
    }

    /// The first input of the current plan (apply it for one knot).
    pub fn first_input(&self) -> Input<NU> {
        self.solver.trajectory().us[0]
    }
    /// The solver (plan, gains, reports).
    pub fn solver(&self) -> &Solver<S, TrackingCost<S, NX, NDX, NU>, NX, NDX, NU, R> {
        &self.solver
    }
    /// Mutable solver (thread pool, callback, settings, cancel token).
    pub fn solver_mut(&mut self) -> &mut Solver<S, TrackingCost<S, NX, NDX, NU>, NX, NDX, NU, R> {
        &mut self.solver
    }
    /// The target.
    pub fn reference(&self) -> &HybridReference<S::Mode, NX, NU> {
        &self.reference
    }
    /// The target's precomputed gain schedule (one entry per target step).
    pub fn reference_gains(&self) -> &Gains<NDX, NU> {
        &self.reference_gains
    }
    /// The settings the MPC was built with.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// Overwrites knots `from..` of the plan (states from `from + 1` when keeping a shifted
    /// plan, inputs, modes, events and gains from `from`) with the target from `knot`.
    fn fill_from_target(&mut self, knot: usize, from: usize) {
        let n = self.settings.horizon;
        let steps = self.reference.steps();
        let first_state = if from == 0 { 0 } else { from + 1 };
        let reference = Arc::clone(&self.reference);
        let traj = self.solver.trajectory_mut();
        for j in first_state..=n {
            traj.xs[j] = reference.state(knot + j);
            traj.modes[j] = reference.mode(knot + j);
        }
        for j in from..n {
            traj.us[j] = reference.input(knot + j);
            traj.events[j].clear();
            traj.events[j].extend_from_slice(reference.events(knot + j));
        }
        traj.recount_transitions();
        let g = self.solver.gains_mut();
        for j in from..n {
            let i = (knot + j).min(steps - 1);
            g.K[j] = self.reference_gains.K[i];
            g.k[j] = self.reference_gains.k[i];
        }
    }

    fn fill_reference_candidate(&mut self, knot: usize) {
        let n = self.settings.horizon;
        let steps = self.reference.steps();
        let enabled = self.settings.reference_candidate;
        let reference = Arc::clone(&self.reference);
        let rc = self.solver.reference_candidate_mut();
        rc.enabled = enabled;
        if !enabled {
            return;
        }
        let target = reference.trajectory();
        rc.traj.t0 = target.t0 + knot as f64 * target.dt;
        for j in 0..=n {
            rc.traj.xs[j] = reference.state(knot + j);
            rc.traj.modes[j] = reference.mode(knot + j);
        }
        for j in 0..n {
            rc.traj.us[j] = reference.input(knot + j);
            rc.traj.events[j].clear();
            rc.traj.events[j].extend_from_slice(reference.events(knot + j));
            let i = (knot + j).min(steps - 1);
            rc.gains.K[j] = self.reference_gains.K[i];
            rc.gains.k[j] = self.reference_gains.k[i];
        }
        rc.traj.recount_transitions();
    }
}
