//! One HiLQR problem on the A1 (no MPC, no IPC): a target, the A1 objective, the solver with
//! the simulator as its line-search engine, and the target's own gain schedule as the seed
//! policy — the set-up of `examples/a1_offline.rs`, the benchmark and the tests.
//!
//! The solve starts like an MPC warm start (IV-B): the target window with its time-varying LQR
//! gains (one backward pass along the target) is rolled out from x₀ in the simulator, and that
//! rollout is the first iterate; the target with those gains stays a candidate of every line
//! search.

use crate::cost::{A1Cost, A1Weights};
use crate::gait::Gait;
use crate::rollout::{SimRollout, SimRolloutSettings};
use crate::system::{FootSlip, A1};
use crate::target::Stand;
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::mpc::HybridReference;
use hilqr::solver::Gains;
use hilqr::solver::SolveReport;
use hilqr::{ExtensionRule, LineSearchMode, Solver, SolverError, SolverSettings, StepLinearization, StepMethod, TransitionLinearization};
use nalgebra::SMatrix;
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
    /// When in 1..`step_sizes`: the line search's first batch rolls out only this many of
    /// the largest step sizes (with α = 0 and the target), the rest only if none is accepted
    /// (`hilqr::solver::LineSearchSettings::first_batch`). 0 (default): all at once, as IV-B.
    pub first_batch: usize,
    /// Abandon a line-search rollout once its partial cost shows it cannot be accepted
    /// (`hilqr::solver::LineSearchSettings::early_stop`; the A1 cost's terms are non-negative).
    /// The same iterates either way. Default true.
    pub early_stop: bool,
    /// Roll out α = 0 (the iterate under the new gains) in every line search
    /// (`hilqr::solver::LineSearchSettings::include_zero_step`). Since the rollouts follow the
    /// iterate's own substeps and motor split it reproduces the iterate (planner/README.md,
    /// "Source 3"), so it is rarely accepted; without it a first batch of two step sizes is one
    /// round of rollouts on two threads instead of two. Default true.
    pub zero_step: bool,
    /// Roll the target candidate out once per solve and rescore that rollout in later line
    /// searches (`hilqr::solver::LineSearchSettings::reuse_reference_rollout`; the same bits).
    /// Default true.
    pub reuse_reference_rollout: bool,
    /// End a solve at its first line search that accepts nothing
    /// (`hilqr::solver::SolverSettings::stop_on_rejection`). Default false.
    pub stop_on_rejection: bool,
    /// Iteration cap. Default 30.
    pub max_iterations: usize,
    /// Converged when |δJ| ≤ this. Default 1e-3.
    pub convergence_tol: f64,
    /// Objective weights.
    pub weights: A1Weights,
    /// Rollout engine settings.
    pub rollout: SimRolloutSettings,
    /// Whether the backward pass's step lets stance feet slide, with the rollout plant's μ
    /// (`rollout.plant.contact.friction`). Default [`FootSlip::Free`]: the first-order
    /// prediction of a solve from 0.3 m/s is right to 8 % with it and 26× too optimistic with
    /// sticking feet (crate README, "Source 2 addressed").
    pub foot_slip: FootSlip,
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
            first_batch: 0,
            early_stop: true,
            zero_step: true,
            reuse_reference_rollout: true,
            stop_on_rejection: false,
            max_iterations: 30,
            convergence_tol: 1e-3,
            weights: A1Weights::default(),
            rollout: SimRolloutSettings::default(),
            foot_slip: FootSlip::Free,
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
        s.line_search.first_batch = self.first_batch;
        s.line_search.early_stop = self.early_stop;
        s.line_search.include_zero_step = self.zero_step;
        s.line_search.reuse_reference_rollout = self.reuse_reference_rollout;
        s.stop_on_rejection = self.stop_on_rejection;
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
    /// The gait target.
    #[error(transparent)]
    Gait(#[from] crate::gait::GaitError),
    /// The simulator parameters.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
}

/// What the problem tracks, and how a robot time maps to its knots.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TargetClock {
    /// The stand: the same at every knot, so every solve compares with its knot 0.
    Constant,
    /// A recorded gait: knot i at `origin + i·Δ` (robot time, s; set by the first solve).
    Gait { origin: Option<f64> },
}

/// A solver on a target (the stand, or a recorded gait), seeded with the target's gain
/// schedule: the time-varying LQR gains along the whole target, computed once.
pub struct TrackingProblem {
    /// The solver.
    pub solver: A1Solver,
    /// The stand (the start pose of the offline problems; the hold pose of a gait).
    pub stand: Stand,
    /// The target with its extensions.
    pub reference: Arc<HybridReference<StanceSet, NX, NUM_MOTORS>>,
    /// Gain schedule per target step (the last one holds past the end).
    target_gains: Gains<NDX, NUM_MOTORS>,
    /// Target knot of the horizon's knot 0.
    offset: usize,
    clock: TargetClock,
}

/// The solver of `settings` on `reference`, without gains yet.
fn build_solver(
    a1: &A1,
    settings: &ProblemSettings,
    reference: &Arc<HybridReference<StanceSet, NX, NUM_MOTORS>>,
    pool: Option<Arc<rayon::ThreadPool>>,
) -> Result<A1Solver, ProblemError> {
    let mut a1 = a1.clone();
    a1.settings.foot_slip = settings.foot_slip;
    a1.settings.friction = settings.rollout.plant.contact.friction;
    let a1 = &a1;
    let cost = A1Cost::new(a1, Arc::clone(reference), settings.horizon, settings.weights, true);
    let engine = SimRollout::new(a1, settings.rollout)?;
    let mut solver = Solver::with_rollout(a1.clone(), cost, settings.solver_settings(), 0.0, settings.dt, settings.horizon, reference.mode(0), engine)?;
    solver.set_thread_pool(pool);
    Ok(solver)
}

impl TrackingProblem {
    /// The stand target: builds the solver and computes the target's gain schedule once.
    pub fn stand(a1: &A1, settings: &ProblemSettings, pool: Option<Arc<rayon::ThreadPool>>) -> Result<Self, ProblemError> {
        let stand = Stand::new(a1, &robot::STAND_POSE)?;
        let reference = Arc::new(stand.reference(a1, settings.horizon + 1, settings.dt)?);
        let mut solver = build_solver(a1, settings, &reference, pool)?;
        let r_stand = if settings.weights.grf_weighted_r { solver.cost.grf_input_weight(&stand.grf) } else { solver.cost.tracking.input_weights[0] };
        solver.cost.tracking.input_weights.iter_mut().for_each(|r| *r = r_stand);
        let mut me = Self { solver, stand, reference, target_gains: Gains::new(settings.horizon), offset: 0, clock: TargetClock::Constant };
        me.load_target();
        me.solver.compute_gains()?;
        me.target_gains = me.solver.gains().clone();
        me.refresh_candidate();
        Ok(me)
    }

    /// A recorded gait as the target (issue 17): its gain schedule is computed window by
    /// window along the whole gait (each window's first half kept, where its terminal cost no
    /// longer matters), with the input weights of eq. 39 from the gait's own forces. Knot 0 of
    /// the gait is put at the robot time of the first solve.
    pub fn gait(a1: &A1, settings: &ProblemSettings, gait: &Gait, pool: Option<Arc<rayon::ThreadPool>>) -> Result<Self, ProblemError> {
        let stand = Stand::new(a1, &robot::STAND_POSE)?;
        let window = (crate::cost::MAX_EXTENSION_S / settings.dt).ceil() as usize + 1;
        let reference = Arc::new(gait.reference(a1, window)?);
        let solver = build_solver(a1, settings, &reference, pool)?;
        let steps = reference.steps();
        let n = settings.horizon;
        let mut me = Self { solver, stand, reference, target_gains: Gains::new(steps), offset: 0, clock: TargetClock::Gait { origin: None } };
        let keep = (n / 2).max(1);
        let mut o = 0;
        while o < steps {
            me.offset = o;
            me.load_target();
            for k in 0..n {
                let r = if settings.weights.grf_weighted_r {
                    me.solver.cost.grf_input_weight(&gait.grf(o + k))
                } else {
                    SMatrix::identity() * settings.weights.r_max
                };
                me.solver.cost.tracking.input_weights[k] = r;
            }
            me.solver.compute_gains()?;
            let last = if o + n >= steps { steps - o } else { keep };
            for k in 0..last.min(n) {
                me.target_gains.K[o + k] = me.solver.gains().K[k];
                me.target_gains.k[o + k] = me.solver.gains().k[k];
            }
            o += last.min(n);
        }
        me.offset = 0;
        me.load_target();
        me.refresh_candidate();
        Ok(me)
    }

    /// Target knot of the horizon's knot 0.
    pub fn offset(&self) -> usize {
        self.offset
    }

    /// The target knot a solve at robot time `t` starts from (0 for the stand; for a gait,
    /// the knot nearest `t` on the gait clock, whose origin is the first call's `t` unless
    /// [`Self::pin_origin`] fixed it; 0 before the origin).
    pub fn offset_at(&mut self, t: f64) -> usize {
        match &mut self.clock {
            TargetClock::Constant => 0,
            TargetClock::Gait { origin } => {
                let o = *origin.get_or_insert(t);
                ((t - o) / self.solver.trajectory().dt).round().max(0.0) as usize
            }
        }
    }

    /// Pins the gait clock: the target's knot 0 at robot time `t` (s) instead of at the first
    /// solve's time, so a planner started mid-walk plans from the gait's knot of its first
    /// state's time, in the phase of the robot's feet. No effect on the stand.
    pub fn pin_origin(&mut self, t: f64) {
        if let TargetClock::Gait { origin } = &mut self.clock {
            *origin = Some(t);
        }
    }

    /// Robot time of the target's knot 0 (None before the first solve of a gait unless pinned;
    /// the stand has no clock).
    pub fn origin(&self) -> Option<f64> {
        match self.clock {
            TargetClock::Constant => None,
            TargetClock::Gait { origin } => origin,
        }
    }

    /// Moves the horizon to target knot `offset`: the cost compares horizon knot k with target
    /// knot offset + k, and the target candidate is that window with its gains. Allocation-free.
    pub fn set_offset(&mut self, offset: usize) {
        self.offset = offset;
        self.solver.cost.tracking.offset = offset;
        self.refresh_candidate();
    }

    fn target_gain(&self, i: usize) -> usize {
        i.min(self.target_gains.len() - 1)
    }

    /// Copies target knot offset + k (state, mode, input, events re-timed onto `traj`'s clock)
    /// into knot k of `traj`, for k in `from..`.
    fn copy_window(
        reference: &HybridReference<StanceSet, NX, NUM_MOTORS>,
        offset: usize,
        traj: &mut hilqr::Trajectory<StanceSet, NX, NUM_MOTORS>,
        from: usize,
    ) {
        let n = traj.horizon();
        let shift = traj.t0 - reference.trajectory().time(offset.min(reference.steps()));
        for k in (from + 1).min(n + 1)..=n {
            traj.xs[k] = reference.state(offset + k);
            traj.modes[k] = reference.mode(offset + k);
        }
        if from == 0 {
            traj.xs[0] = reference.state(offset);
            traj.modes[0] = reference.mode(offset);
        }
        for k in from..n {
            traj.us[k] = reference.input(offset + k);
            traj.events[k].clear();
            if offset + k < reference.steps() {
                for e in reference.events(offset + k) {
                    let mut e = *e;
                    e.t += shift;
                    traj.events[k].push(e);
                }
            }
        }
        traj.recount_transitions();
    }

    /// Writes the target window into the solver's iterate.
    fn load_target(&mut self) {
        let reference = Arc::clone(&self.reference);
        Self::copy_window(&reference, self.offset, self.solver.trajectory_mut(), 0);
    }

    /// The target window at the current offset, with its gains, as the line search's extra
    /// candidate.
    fn refresh_candidate(&mut self) {
        let reference = Arc::clone(&self.reference);
        let t0 = self.solver.trajectory().t0;
        let n = self.solver.horizon();
        let offset = self.offset;
        let g_last = self.target_gains.len() - 1;
        let (tg_k, tg_ff) = (&self.target_gains.K, &self.target_gains.k);
        let rc = self.solver.reference_candidate_mut();
        rc.traj.t0 = t0;
        Self::copy_window(&reference, offset, &mut rc.traj, 0);
        for k in 0..n {
            let i = (offset + k).min(g_last);
            rc.gains.K[k] = tg_k[i];
            rc.gains.k[k] = tg_ff[i];
        }
        rc.enabled = true;
    }

    /// After `Solver::shift_horizon`, overwrites the freed knots `from..` (states from
    /// `from + 1`, inputs, modes and gains from `from`) with the target at the current offset
    /// and its gain schedule.
    pub fn fill_tail(&mut self, from: usize) {
        let reference = Arc::clone(&self.reference);
        let offset = self.offset;
        let n = self.solver.horizon();
        Self::copy_window(&reference, offset, self.solver.trajectory_mut(), from);
        for k in from..n {
            let i = self.target_gain(offset + k);
            let (kk, kf) = (self.target_gains.K[i], self.target_gains.k[i]);
            let g = self.solver.gains_mut();
            g.K[k] = kk;
            g.k[k] = kf;
        }
    }

    /// Solves from (x₀, mode₀) at the current offset: the target's gain schedule rolled out
    /// from x₀ is the first iterate (see the module docs). Can be called again from another
    /// start.
    pub fn solve(&mut self, x0: &State, mode0: StanceSet) -> Result<SolveReport<StanceSet>, SolverError> {
        self.refresh_candidate();
        self.load_target();
        let offset = self.offset;
        let n = self.solver.horizon();
        for k in 0..n {
            let i = self.target_gain(offset + k);
            let (kk, kf) = (self.target_gains.K[i], self.target_gains.k[i]);
            let g = self.solver.gains_mut();
            g.K[k] = kk;
            g.k[k] = kf;
        }
        self.solver.solve_warm(x0, mode0)
    }
}
