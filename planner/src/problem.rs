//! One HiLQR problem on the A1 (no MPC, no IPC): a target, the A1 objective, the solver with
//! the simulator as its line-search engine, and the target's own gain schedule as the seed
//! policy — the set-up of `examples/a1_offline.rs`, the benchmark and the tests.
//!
//! The solve starts like an MPC warm start (IV-B): the target window with its time-varying LQR
//! gains (one backward pass along the target) is rolled out from x₀ in the simulator, and that
//! rollout is the first iterate; the target with those gains stays a candidate of every line
//! search.

use crate::cost::{A1Cost, A1Weights};
use crate::rollout::{SimRollout, SimRolloutSettings};
use crate::system::A1;
use crate::target::Stand;
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::mpc::HybridReference;
use hilqr::solver::SolveReport;
use hilqr::{ExtensionRule, LineSearchMode, Solver, SolverError, SolverSettings, StepLinearization, StepMethod, TransitionLinearization};
use robot::{NDX, NUM_MOTORS, NX};
use std::sync::Arc;

/// The solver type of an A1 problem.
pub type A1Solver = Solver<A1, A1Cost, NX, NDX, NUM_MOTORS, SimRollout>;

/// How a problem is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProblemSettings {
    /// Knot intervals N. Default 50.
    pub horizon: usize,
    /// Knot interval Δ, s. Default 0.01.
    pub dt: f64,
    /// Simulator substeps per knot. Default 10 (1 ms, what the plant runs).
    pub substeps: usize,
    /// Ξ or D_xR through transitions. Default Ξ.
    pub transition: TransitionLinearization,
    /// Where a knot's event is placed in its linearisation. Default
    /// [`StepLinearization::Exact`] (A = A_post·Ξ·A_pre), not the paper's event-at-end
    /// (eq. 27-28): against the simulator the exact composition predicts a liftoff knot to 0.7 %
    /// where event-at-end is off by 80 % (`examples/step_choice.rs`, crate README).
    pub step_linearization: StepLinearization,
    /// Extension rule. Default [`ExtensionRule::ByModeWithin`] 50 ms.
    pub extension: ExtensionRule,
    /// Step sizes of the parallel line search. Default 12 (the paper's).
    pub step_sizes: usize,
    /// Iteration cap. Default 30.
    pub max_iterations: usize,
    /// Converged when |δJ| ≤ this. Default 1e-3.
    pub convergence_tol: f64,
    /// Objective weights.
    pub weights: A1Weights,
    /// Rollout engine settings.
    pub rollout: SimRolloutSettings,
}

impl Default for ProblemSettings {
    fn default() -> Self {
        Self {
            horizon: 50,
            dt: 0.01,
            substeps: 10,
            transition: TransitionLinearization::Saltation,
            step_linearization: StepLinearization::Exact,
            extension: ExtensionRule::ByModeWithin { window_ms: 50 },
            step_sizes: 12,
            max_iterations: 30,
            convergence_tol: 1e-3,
            weights: A1Weights::default(),
            rollout: SimRolloutSettings::default(),
        }
    }
}

impl ProblemSettings {
    /// The hilqr settings these choices make.
    pub fn solver_settings(&self) -> SolverSettings {
        let mut s = SolverSettings {
            transition: self.transition,
            step_linearization: self.step_linearization,
            extension: self.extension,
            convergence_tol: self.convergence_tol,
            max_iterations: self.max_iterations,
            substeps: self.substeps,
            line_search: hilqr::solver::LineSearchSettings::parallel(self.step_sizes),
            max_segments: 64,
            ..SolverSettings::default()
        };
        s.line_search.mode = LineSearchMode::Parallel;
        s.integrator.method = StepMethod::Exact;
        s
    }
}

/// Why a problem could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The model.
    #[error(transparent)]
    Dynamics(#[from] dynamics::DynamicsError),
    /// The target.
    #[error(transparent)]
    Reference(#[from] hilqr::mpc::ReferenceError),
    /// The solver.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The simulator parameters.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
}

/// A solver on the stand target, seeded with the target's gain schedule.
pub struct StandProblem {
    /// The solver.
    pub solver: A1Solver,
    /// The stand.
    pub stand: Stand,
    /// The target (the stand at every knot).
    pub reference: Arc<HybridReference<StanceSet, NX, NUM_MOTORS>>,
}

impl StandProblem {
    /// Builds the solver and computes the target's gain schedule once.
    pub fn new(a1: &A1, settings: &ProblemSettings, pool: Option<Arc<rayon::ThreadPool>>) -> Result<Self, ProblemError> {
        let stand = Stand::new(a1, &robot::STAND_POSE)?;
        let reference = Arc::new(stand.reference(a1, settings.horizon + 1, settings.dt)?);
        let mut cost = A1Cost::new(a1, Arc::clone(&reference), settings.horizon, settings.weights, true);
        let r_stand = if settings.weights.grf_weighted_r { cost.grf_input_weight(&stand.grf) } else { cost.tracking.input_weights[0] };
        cost.tracking.input_weights.iter_mut().for_each(|r| *r = r_stand);
        let engine = SimRollout::new(a1, settings.rollout)?;
        let mut solver = Solver::with_rollout(a1.clone(), cost, settings.solver_settings(), 0.0, settings.dt, settings.horizon, StanceSet::ALL4, engine)?;
        solver.set_thread_pool(pool);
        let mut me = Self { solver, stand, reference };
        me.load_target();
        me.solver.compute_gains()?;
        let gains = me.solver.gains().clone();
        let window = me.solver.trajectory().clone();
        let rc = me.solver.reference_candidate_mut();
        rc.traj = window;
        rc.gains = gains;
        rc.enabled = true;
        Ok(me)
    }

    /// Writes the target window into the solver's iterate.
    fn load_target(&mut self) {
        let reference = Arc::clone(&self.reference);
        let t = self.solver.trajectory_mut();
        for k in 0..t.xs.len() {
            t.xs[k] = reference.state(k);
            t.modes[k] = reference.mode(k);
        }
        for k in 0..t.us.len() {
            t.us[k] = reference.input(k);
            t.events[k].clear();
        }
        t.recount_transitions();
    }

    /// After `Solver::shift_horizon`, overwrites the freed knots `from..` (states from
    /// `from + 1`, inputs, modes and gains from `from`) with the target and its gain schedule.
    pub fn fill_tail(&mut self, from: usize) {
        let reference = Arc::clone(&self.reference);
        let n = self.solver.horizon();
        let t = self.solver.trajectory_mut();
        for k in (from + 1).min(n + 1)..=n {
            t.xs[k] = reference.state(k);
            t.modes[k] = reference.mode(k);
        }
        for k in from..n {
            t.us[k] = reference.input(k);
            t.events[k].clear();
        }
        t.recount_transitions();
        let rc = self.solver.reference_candidate_mut().gains.clone();
        let g = self.solver.gains_mut();
        for k in from..n {
            g.K[k] = rc.K[k];
            g.k[k] = rc.k[k];
        }
    }

    /// Solves from (x₀, mode₀): the target's gain schedule rolled out from x₀ is the first
    /// iterate (see the module docs). Can be called again from another start.
    pub fn solve(&mut self, x0: &State, mode0: StanceSet) -> Result<SolveReport<StanceSet>, SolverError> {
        self.load_target();
        let rc = self.solver.reference_candidate_mut().gains.clone();
        self.solver.gains_mut().K.copy_from_slice(&rc.K);
        self.solver.gains_mut().k.copy_from_slice(&rc.k);
        self.solver.solve_warm(x0, mode0)
    }
}
