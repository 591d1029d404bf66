//! The [`Solver`]: buffers, solve entry points (seed, resume, warm start) and the iteration
//! loop. The line search lives in [`super::line_search`].

use super::backward::{self, ExpectedReduction, Gains};
use super::forward::{self, rollout_cost};
use super::line_search::{acceptance_limit, candidate_expected, LineSearchOutcome};
use super::linearize::{linearize_step, PreEventMap};
use super::realtime::{CancelToken, ImprovedIterate, IterateCallback};
use super::settings::{LineSearchMode, SolverSettings};
use super::{IterationRecord, LineSearchRecord, ModeSequence, SolveReport, SolveStatus, SolverError};
use crate::cost::Cost;
use crate::integrator::StepMethod;
use crate::rollout::{
    BatchBudget, BatchRollout, Candidate, CostOf, EventDrivenRollout, PolicyBatch, PolicyScratch, RolloutBuffer, RolloutShape, RolloutSlot, RolloutSpec,
};
use crate::system::{HybridSystem, Input, InputMatrix, State, TangentMatrix};
use crate::trajectory::Trajectory;
use std::sync::Arc;
use std::time::Instant;

/// The MPC target over the solver's horizon with its precomputed gain schedule (IV-B): one
/// more candidate of every parallel line search and of every warm start.
#[derive(Clone, Debug)]
pub struct ReferenceCandidate<M, const NX: usize, const NDX: usize, const NU: usize> {
    /// The target window (states, inputs, modes, events; `transitions_before` counted from
    /// its first knot).
    pub traj: Trajectory<M, NX, NU>,
    /// Its gains (u_ff = 0 for a gain schedule computed on the target itself).
    pub gains: Gains<NDX, NU>,
    /// Whether the candidate is used.
    pub enabled: bool,
}

/// Hybrid iLQR over a fixed horizon, generic over the system, the cost and the rollout engine
/// `R` used by the line search (default: the event-driven integrator).
pub struct Solver<S, C, const NX: usize, const NDX: usize, const NU: usize, R = EventDrivenRollout>
where
    S: HybridSystem<NX, NDX, NU>,
    R: BatchRollout<S::Mode, NX, NDX, NU>,
{
    /// The system (immutable model).
    pub system: S,
    /// The objective.
    pub cost: C,
    /// Settings (may be changed between solves).
    pub settings: SolverSettings,
    pub(super) rollout: R,
    pub(super) data: S::Data,
    pub(super) reference: RolloutBuffer<S::Mode, NX, NU>,
    pub(super) gains: Gains<NDX, NU>,
    a: Vec<TangentMatrix<NDX>>,
    b: Vec<InputMatrix<NDX, NU>>,
    pre_maps: Vec<Vec<PreEventMap<NDX, NU>>>,
    history: Vec<IterationRecord<S::Mode>>,
    pub(super) x0: State<NX>,
    pub(super) mode0: S::Mode,
    pub(super) slots: Vec<RolloutSlot<S::Mode, S::Data, R::Workspace, NX, NU>>,
    pub(super) candidates: Vec<Candidate>,
    pub(super) reference_candidate: ReferenceCandidate<S::Mode, NX, NDX, NU>,
    pub(super) generation: u64,
    pub(super) pool: Option<Arc<rayon::ThreadPool>>,
    on_iterate: Option<IterateCallback<S::Mode, NX, NDX, NU>>,
    pub(super) cancel: CancelToken,
    /// True while `gains` come from a backward pass linearised at the current reference (so
    /// K_k tracks knot k); false after a new reference was swapped in, whose own rollout
    /// applied `gains.K[reference.gain_knots[k]]`.
    gains_at_reference: bool,
    /// What the current iteration's line search has scored so far.
    pub(super) line_search_log: LineSearchRecord,
    /// Per candidate of the batch being rolled out, the cost above which it is abandoned.
    pub(super) budget_limits: Vec<f64>,
    /// The reference candidate's last complete rollout from this solve's start
    /// ([`super::settings::LineSearchSettings::reuse_reference_rollout`]).
    reference_rollout: RolloutBuffer<S::Mode, NX, NU>,
    /// Whether `reference_rollout` is that of the current start, window and settings; cleared
    /// by everything that could change it (a new solve, the candidate's or the iterate's
    /// window edited, a resume under possibly new settings).
    reference_rollout_valid: bool,
}

impl<S, C, const NX: usize, const NDX: usize, const NU: usize> Solver<S, C, NX, NDX, NU, EventDrivenRollout>
where
    S: HybridSystem<NX, NDX, NU> + Sync,
    C: Cost<S::Mode, NX, NDX, NU> + Sync,
{
    /// Sizes every buffer for `n` steps of `dt` from `t0`. `mode` only initialises buffers.
    /// The line search rolls out through the event-driven integrator.
    pub fn new(system: S, cost: C, settings: SolverSettings, t0: f64, dt: f64, n: usize, mode: S::Mode) -> Result<Self, SolverError> {
        Self::with_rollout(system, cost, settings, t0, dt, n, mode, EventDrivenRollout)
    }
}

impl<S, C, const NX: usize, const NDX: usize, const NU: usize, R> Solver<S, C, NX, NDX, NU, R>
where
    S: HybridSystem<NX, NDX, NU> + Sync,
    C: Cost<S::Mode, NX, NDX, NU> + Sync,
    R: BatchRollout<S::Mode, NX, NDX, NU>,
{
    /// Like [`Solver::new`], with the line search's rollouts done by `rollout` (e.g. a
    /// time-stepping simulator).
    #[allow(clippy::too_many_arguments)]
    pub fn with_rollout(system: S, cost: C, settings: SolverSettings, t0: f64, dt: f64, n: usize, mode: S::Mode, rollout: R) -> Result<Self, SolverError> {
        if n == 0 || dt.is_nan() || dt <= 0.0 || !dt.is_finite() {
            return Err(SolverError::InvalidHorizon { n, dt });
        }
        if settings.line_search.max_tries == 0 || !(settings.line_search.alpha_factor > 0.0 && settings.line_search.alpha_factor < 1.0) {
            return Err(SolverError::Settings("line search needs max_tries ≥ 1 and 0 < alpha_factor < 1"));
        }
        if settings.max_segments < 1 || settings.integrator.max_events_per_step < 1 {
            return Err(SolverError::Settings("max_segments and max_events_per_step must be ≥ 1"));
        }
        if settings.substeps < 1 {
            return Err(SolverError::Settings("substeps must be ≥ 1"));
        }
        let mut data = system.create_data();
        if settings.integrator.method == StepMethod::Exact && system.exact_flow(&mut data, mode, t0, &State::zeros(), &Input::zeros(), dt, None).is_none() {
            return Err(SolverError::NoExactFlow);
        }
        let me = settings.integrator.max_events_per_step;
        let shape = RolloutShape { knots: n, substeps: settings.substeps, max_events_per_step: me, forces_per_knot: rollout.forces_per_knot() };
        let mut s = Self {
            data,
            reference: RolloutBuffer::new(&shape, t0, dt, mode),
            gains: Gains::new(n),
            a: vec![TangentMatrix::zeros(); n],
            b: vec![InputMatrix::zeros(); n],
            pre_maps: (0..n).map(|_| Vec::with_capacity(me)).collect(),
            history: Vec::with_capacity(settings.max_iterations + 1),
            x0: State::zeros(),
            mode0: mode,
            slots: Vec::new(),
            candidates: Vec::with_capacity(settings.line_search.max_tries + 2),
            line_search_log: LineSearchRecord::EMPTY,
            budget_limits: Vec::with_capacity(settings.line_search.max_tries + 2),
            reference_candidate: ReferenceCandidate { traj: Trajectory::new(n, t0, dt, mode, me), gains: Gains::new(n), enabled: false },
            reference_rollout: RolloutBuffer::new(&shape, t0, dt, mode),
            reference_rollout_valid: false,
            generation: 0,
            pool: None,
            on_iterate: None,
            cancel: CancelToken::new(),
            gains_at_reference: false,
            rollout,
            system,
            cost,
            settings,
        };
        s.ensure_slots(s.slots_needed());
        Ok(s)
    }

    /// The current reference (after a solve: the solution).
    pub fn trajectory(&self) -> &Trajectory<S::Mode, NX, NU> {
        &self.reference.traj
    }
    /// Mutable access to the reference (for warm starts that shift or replace it).
    pub fn trajectory_mut(&mut self) -> &mut Trajectory<S::Mode, NX, NU> {
        self.reference_rollout_valid = false;
        &mut self.reference.traj
    }
    /// The reference as the rollout engine returned it (with event substeps and contact forces).
    pub fn reference_rollout(&self) -> &RolloutBuffer<S::Mode, NX, NU> {
        &self.reference
    }
    /// The gains of the last backward pass.
    pub fn gains(&self) -> &Gains<NDX, NU> {
        &self.gains
    }
    /// Mutable gains (a warm start's feedback policy is the reference with these gains).
    pub fn gains_mut(&mut self) -> &mut Gains<NDX, NU> {
        &mut self.gains
    }
    /// Number of steps N.
    pub fn horizon(&self) -> usize {
        self.reference.horizon()
    }
    /// The rollout engine.
    pub fn rollout_engine(&self) -> &R {
        &self.rollout
    }
    /// The MPC reference candidate (set its window and `enabled`; see [`ReferenceCandidate`]).
    pub fn reference_candidate_mut(&mut self) -> &mut ReferenceCandidate<S::Mode, NX, NDX, NU> {
        self.reference_rollout_valid = false;
        &mut self.reference_candidate
    }
    /// The thread pool of parallel line searches (`None`: the calling thread runs the batch).
    pub fn set_thread_pool(&mut self, pool: Option<Arc<rayon::ThreadPool>>) {
        self.pool = pool;
    }
    /// Installs (or removes) the hook that receives every improved iterate.
    pub fn set_iterate_callback(&mut self, callback: Option<IterateCallback<S::Mode, NX, NDX, NU>>) {
        self.on_iterate = callback;
    }
    /// The knot of [`Solver::gains`] whose K tracks the current reference at knot `k` (what a
    /// tracker should apply there): `k` itself when the last backward pass was linearised at
    /// this reference, else the knot whose gains the reference's own rollout applied
    /// (`gain_knots[k]`; it differs from `k` where that rollout followed an extension). After
    /// a solve that ended right after an accepted step the gains are the previous pass's.
    pub fn tracking_gain_knot(&self, k: usize) -> usize {
        if self.gains_at_reference {
            k
        } else {
            self.reference.gain_knots.get(k).copied().unwrap_or(k)
        }
    }

    /// A handle that cancels the solve in progress (from any thread).
    pub fn cancel_token(&self) -> CancelToken {
        self.cancel.clone()
    }

    /// Receding-horizon shift by `k` knots: the reference and the gains are rotated in place,
    /// t₀ advances by k·Δ; the `k` freed tail knots hold the last valid knot (overwrite them
    /// through [`Solver::trajectory_mut`] and [`Solver::gains_mut`]).
    pub fn shift_horizon(&mut self, k: usize) {
        self.reference_rollout_valid = false;
        self.reference.traj.shift(k);
        self.gains.shift(k);
    }

    /// Solves from (x0, mode0) seeded with the open-loop inputs `seed` (length N).
    pub fn solve(&mut self, x0: &State<NX>, mode0: S::Mode, seed: &[Input<NU>]) -> Result<SolveReport<S::Mode>, SolverError> {
        if seed.len() != self.horizon() {
            return Err(SolverError::SeedLength { got: seed.len(), expected: self.horizon() });
        }
        if !seed.iter().all(|u| u.iter().all(|v| v.is_finite())) {
            return Err(SolverError::NonFinite);
        }
        self.solve_from_policy(x0, mode0, &mut |k, _, _| seed[k])
    }

    /// Solves from (x0, mode0) seeded with the rollout of `policy(k, x_k, mode_k)`.
    pub fn solve_from_policy(
        &mut self,
        x0: &State<NX>,
        mode0: S::Mode,
        policy: &mut dyn FnMut(usize, &State<NX>, S::Mode) -> Input<NU>,
    ) -> Result<SolveReport<S::Mode>, SolverError> {
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(SolverError::NonFinite);
        }
        let start = Instant::now();
        self.begin_solve(x0, mode0);
        let seeded = forward::rollout(&self.system, &mut self.data, &self.cost, &self.settings.integrator, x0, mode0, policy, &mut self.reference.traj);
        // A seed rolled out on the model has no engine forces: a cost on contact forces sees
        // zeros until the first line search (seed such costs with `solve_warm` instead).
        self.reference.contact_forces.fill(0.0);
        if seeded.is_err() || !self.reference.traj.cost.is_finite() {
            return Ok(self.report(SolveStatus::NumericalFailure, 0, f64::INFINITY, 0.0, start));
        }
        Ok(self.iterate(start))
    }

    /// Continues iterating from the current reference (which must have been rolled out from
    /// the current start state).
    pub fn resume(&mut self) -> SolveReport<S::Mode> {
        self.reference_rollout_valid = false;
        self.history.clear();
        self.cancel.clear();
        self.ensure_slots(self.slots_needed());
        self.iterate(Instant::now())
    }

    /// Warm start (receding horizon): from the new state (x0, mode0), roll out the current
    /// reference's feedback policy u = u_k + K_k (x ⊖ x_k) (α = 0, with the reference-extension
    /// rule) and, when enabled, the reference candidate with its gains; the cheaper becomes
    /// the new reference; then iterate. Call after [`Solver::shift_horizon`].
    pub fn solve_warm(&mut self, x0: &State<NX>, mode0: S::Mode) -> Result<SolveReport<S::Mode>, SolverError> {
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(SolverError::NonFinite);
        }
        let start = Instant::now();
        self.begin_solve(x0, mode0);
        self.candidates.clear();
        self.candidates.push(Candidate::Step(0.0));
        if self.reference_candidate.enabled {
            self.candidates.push(Candidate::Reference);
        }
        self.ensure_slots(self.candidates.len());
        self.rollout_candidates();
        let mut best: Option<(usize, f64)> = None;
        for i in 0..self.candidates.len() {
            let slot = &mut self.slots[i];
            if slot.status.is_ok() {
                let c = rollout_cost(&self.cost, &mut slot.buffer);
                if c.is_finite() && best.is_none_or(|(_, b)| c < b) {
                    best = Some((i, c));
                }
            }
        }
        let Some((w, _)) = best else {
            return Ok(self.report(SolveStatus::NumericalFailure, 0, f64::INFINITY, 0.0, start));
        };
        std::mem::swap(&mut self.reference, &mut self.slots[w].buffer);
        self.gains_at_reference = false;
        if self.candidates[w] == Candidate::Reference {
            self.gains.K.copy_from_slice(&self.reference_candidate.gains.K);
            self.gains.k.copy_from_slice(&self.reference_candidate.gains.k);
        }
        Ok(self.iterate(start))
    }

    /// Where the current reference's feedback policy (α = 0, as a warm start rolls it out) takes
    /// the system from (x0, mode0) after `knot` steps, through the rollout engine: the state a
    /// real-time MPC expects the robot to reach while it solves, following the plan it has now.
    /// None when the rollout fails or `knot` is past the horizon. Leaves the solve's buffers
    /// as a new solve would find them.
    pub fn predict(&mut self, x0: &State<NX>, mode0: S::Mode, knot: usize) -> Option<(State<NX>, S::Mode)> {
        if knot > self.horizon() || !x0.iter().all(|v| v.is_finite()) {
            return None;
        }
        self.begin_solve(x0, mode0);
        self.candidates.clear();
        self.candidates.push(Candidate::Step(0.0));
        self.rollout_candidates();
        let slot = &self.slots[0];
        let x = slot.buffer.traj.xs[knot];
        (slot.status.is_ok() && x.iter().all(|v| v.is_finite())).then_some((x, slot.buffer.traj.modes[knot]))
    }

    /// Linearises the current reference and runs one backward pass (μ raised only as far as
    /// needed for positive definiteness), leaving the gains in [`Solver::gains`]. On a
    /// reference that is itself optimal for the cost (an MPC target under its own tracking
    /// cost) this is the reference's gain schedule: u_ff = 0 and K the time-varying LQR gains.
    pub fn compute_gains(&mut self) -> Result<ExpectedReduction, SolverError> {
        self.linearize_reference();
        let (mut mu, mut mu_step) = (self.settings.regularization.mu_init, 1.0);
        self.regularized_backward_pass(&mut mu, &mut mu_step).map_err(|knot| SolverError::NotPositiveDefinite { knot })
    }

    /// One backward pass on the linearised reference, raising μ (with its step) until
    /// Q_uu + μI is positive definite; on success the gains are the reference's. Err: the knot
    /// where it still failed at `mu_max`.
    fn regularized_backward_pass(&mut self, mu: &mut f64, mu_step: &mut f64) -> Result<ExpectedReduction, usize> {
        let reg = self.settings.regularization;
        loop {
            match backward::backward_pass_with_forces(
                &self.cost,
                &self.reference.traj,
                &self.reference.contact_forces,
                self.reference.forces_per_knot,
                &self.a,
                &self.b,
                &self.pre_maps,
                *mu,
                &mut self.gains,
            ) {
                Ok(r) => {
                    self.gains_at_reference = true;
                    return Ok(r);
                }
                Err(e) => {
                    *mu_step = mu_step.max(1.0) * reg.factor;
                    *mu = (*mu * *mu_step).max(reg.mu_min);
                    if *mu > reg.mu_max {
                        return Err(e.k);
                    }
                }
            }
        }
    }

    fn begin_solve(&mut self, x0: &State<NX>, mode0: S::Mode) {
        self.reference_rollout_valid = false;
        self.x0 = *x0;
        self.mode0 = mode0;
        self.history.clear();
        self.cancel.clear();
        self.gains_at_reference = false;
        self.ensure_slots(self.slots_needed());
    }

    /// Slots one solve needs under the current settings.
    fn slots_needed(&self) -> usize {
        match self.settings.line_search.mode {
            LineSearchMode::Backtracking => 1,
            LineSearchMode::Parallel => self.settings.line_search.max_tries + 2,
        }
    }

    /// Grows the slot pool (allocates only when the settings ask for more than before).
    pub(super) fn ensure_slots(&mut self, count: usize) {
        let n = self.horizon();
        let shape = RolloutShape {
            knots: n,
            substeps: self.settings.substeps.max(1),
            max_events_per_step: self.settings.integrator.max_events_per_step,
            forces_per_knot: self.rollout.forces_per_knot(),
        };
        while self.slots.len() < count {
            let scratch = PolicyScratch::new(self.system.create_data(), self.settings.max_segments, n);
            let ws = self.rollout.create_workspace(&shape);
            self.slots.push(RolloutSlot::new(&shape, scratch, ws, self.mode0));
        }
    }

    /// Rolls out `self.candidates` into the first slots through the engine's batch call.
    pub(super) fn rollout_candidates(&mut self) {
        self.rollout_candidates_from(0, None);
    }

    /// Whether this solve's line searches may abandon candidates ([`crate::rollout::budget`]).
    pub(super) fn early_stop(&self) -> bool {
        self.settings.line_search.early_stop && self.cost.terms_are_nonnegative()
    }

    /// Rolls out `self.candidates[from..]` into slots `from..` (the earlier slots keep theirs).
    /// With the backward pass's expected reduction `red` (a line search, not a warm start) and
    /// [`Solver::early_stop`], each candidate is abandoned once it cannot be accepted.
    pub(super) fn rollout_candidates_from(&mut self, from: usize, red: Option<&ExpectedReduction>) {
        self.generation += 1;
        let st = self.settings;
        let spec = RolloutSpec { t0: self.reference.traj.t0, dt: self.reference.traj.dt, substeps: st.substeps.max(1), x0: self.x0, mode0: self.mode0 };
        let with_reference = self.reference_candidate.enabled;
        let budgeted = red.filter(|_| self.early_stop());
        self.budget_limits.clear();
        if let Some(red) = budgeted {
            let j0 = self.reference.traj.cost;
            let ratio = st.line_search.accept_ratio;
            // A reference rollout that will be kept runs to the end, abandoned or not.
            let keep = st.line_search.reuse_reference_rollout && !self.reference_rollout_valid;
            self.budget_limits.extend(self.candidates[from..].iter().map(|c| match c {
                Candidate::Reference if keep => f64::INFINITY,
                _ => acceptance_limit(j0, candidate_expected(red, *c), ratio),
            }));
        }
        let scorer = CostOf::<C, NDX>(&self.cost);
        let end = self.candidates.len().min(self.slots.len());
        // The reference candidate is always last: a kept rollout of it takes its slot.
        let reuse = st.line_search.reuse_reference_rollout && self.reference_rollout_valid && end > from && self.candidates[end - 1] == Candidate::Reference;
        let rolled = if reuse { end - 1 } else { end };
        let batch = PolicyBatch {
            system: &self.system,
            integrator: &st.integrator,
            rule: st.extension,
            iterate: (&self.reference.traj, &self.gains, 2 * self.generation),
            reference: with_reference.then_some((&self.reference_candidate.traj, &self.reference_candidate.gains, 2 * self.generation + 1)),
            candidates: &self.candidates[from..rolled],
            budget: budgeted.map(|_| BatchBudget { cost: &scorer, limits: &self.budget_limits[..rolled - from] }),
        };
        if rolled > from {
            self.rollout.rollout_batch(self.pool.as_deref(), &spec, &batch, &mut self.slots[from..rolled]);
        }
        if reuse {
            let slot = &mut self.slots[end - 1];
            slot.buffer.copy_from(&self.reference_rollout);
            slot.status = Ok(());
        } else if st.line_search.reuse_reference_rollout {
            if let Some(i) = (from..end).find(|&i| self.candidates[i] == Candidate::Reference && self.slots[i].status.is_ok()) {
                self.reference_rollout.copy_from(&self.slots[i].buffer);
                self.reference_rollout_valid = true;
            }
        }
    }

    /// Budget or explicit cancellation, if either has ended the solve.
    pub(super) fn interruption(&self, start: Instant) -> Option<SolveStatus> {
        if self.cancel.is_cancelled() {
            return Some(SolveStatus::Cancelled);
        }
        if self.settings.time_budget.is_some_and(|b| start.elapsed() >= b) {
            return Some(SolveStatus::TimeBudget);
        }
        None
    }

    /// Lets the cost see the new iterate, then rescores it under the cost's current weights.
    fn adopt_iterate(&mut self) {
        self.cost.observe_iterate_on(&self.reference, self.pool.as_deref());
        rollout_cost(&self.cost, &mut self.reference);
    }

    fn iterate(&mut self, start: Instant) -> SolveReport<S::Mode> {
        self.adopt_iterate();
        let st = self.settings;
        let reg = st.regularization;
        let mut mu = reg.mu_init;
        let mut mu_step = 1.0f64;
        let mut dj = f64::INFINITY;
        self.history.push(IterationRecord {
            iteration: 0,
            cost: self.reference.traj.cost,
            dj: f64::NAN,
            alpha: 0.0,
            candidate: None,
            mu,
            modes: ModeSequence::from_trajectory(&self.reference.traj),
            line_search: LineSearchRecord::EMPTY,
            wall_time: start.elapsed(),
        });
        self.linearize_reference();
        let mut iteration = 0;
        loop {
            if iteration >= st.max_iterations {
                return self.report(SolveStatus::IterationCap, iteration, dj, mu, start);
            }
            if let Some(status) = self.interruption(start) {
                return self.report(status, iteration, dj, mu, start);
            }
            iteration += 1;
            self.line_search_log = LineSearchRecord::EMPTY;
            let Ok(red) = self.regularized_backward_pass(&mut mu, &mut mu_step) else {
                return self.report(SolveStatus::NumericalFailure, iteration, dj, mu, start);
            };
            dj = red.unregularized.abs();
            if !dj.is_finite() && red.unregularized != f64::NEG_INFINITY {
                return self.report(SolveStatus::NumericalFailure, iteration, dj, mu, start);
            }
            if dj <= st.convergence_tol {
                self.push_record(iteration, 0.0, None, dj, mu, start);
                return self.report(SolveStatus::Converged, iteration, dj, mu, start);
            }
            let outcome = match st.line_search.mode {
                LineSearchMode::Backtracking => self.line_search_backtracking(&red, start),
                LineSearchMode::Parallel => self.line_search_parallel(&red),
            };
            match outcome {
                LineSearchOutcome::Accepted { slot, candidate } => {
                    std::mem::swap(&mut self.reference, &mut self.slots[slot].buffer);
                    self.gains_at_reference = false;
                    self.adopt_iterate();
                    self.linearize_reference();
                    // Decrease μ (Tassa et al.).
                    mu_step = (mu_step / reg.factor).min(1.0 / reg.factor);
                    mu = if mu * mu_step > reg.mu_min { mu * mu_step } else { 0.0 };
                    let alpha = match candidate {
                        Candidate::Step(a) => a,
                        Candidate::Reference => 0.0,
                    };
                    self.push_record(iteration, alpha, Some(candidate), dj, mu, start);
                    if let Some(cb) = self.on_iterate.as_mut() {
                        cb(&ImprovedIterate {
                            iteration,
                            cost: self.reference.traj.cost,
                            dj,
                            candidate,
                            elapsed: start.elapsed(),
                            trajectory: &self.reference.traj,
                            gains: &self.gains,
                            rollout: &self.reference,
                        });
                    }
                }
                LineSearchOutcome::Rejected => {
                    mu_step = mu_step.max(1.0) * reg.factor;
                    mu = (mu * mu_step).max(reg.mu_min);
                    self.push_record(iteration, 0.0, None, dj, mu, start);
                    if mu > reg.mu_max || st.stop_on_rejection {
                        return self.report(SolveStatus::LineSearchFailed, iteration, dj, mu, start);
                    }
                }
                LineSearchOutcome::Interrupted(status) => {
                    return self.report(status, iteration, dj, mu, start);
                }
            }
        }
    }

    fn push_record(&mut self, iteration: usize, alpha: f64, candidate: Option<Candidate>, dj: f64, mu: f64, start: Instant) {
        if self.history.len() < self.history.capacity() {
            self.history.push(IterationRecord {
                iteration,
                cost: self.reference.traj.cost,
                dj,
                alpha,
                candidate,
                mu,
                modes: ModeSequence::from_trajectory(&self.reference.traj),
                line_search: self.line_search_log,
                wall_time: start.elapsed(),
            });
        }
    }

    fn report(&self, status: SolveStatus, iterations: usize, dj: f64, mu: f64, start: Instant) -> SolveReport<S::Mode> {
        SolveReport { status, iterations, cost: self.reference.traj.cost, dj, mu, solve_time: start.elapsed(), history: self.history.clone() }
    }

    /// Linearises every step of the reference: knots in parallel on the solver's pool when it
    /// has one (each worker with the system data of one rollout slot, so nothing is allocated
    /// and every knot's result is independent of which thread computed it), else serially.
    fn linearize_reference(&mut self) {
        let r = &self.reference.traj;
        let n = r.horizon();
        let want_pre = self.cost.has_transition_cost();
        let (sys, st) = (&self.system, &self.settings);
        let one = |data: &mut S::Data, k: usize, a: &mut TangentMatrix<NDX>, b: &mut InputMatrix<NDX, NU>, pre: &mut Vec<PreEventMap<NDX, NU>>| {
            linearize_step(
                sys,
                data,
                &st.integrator,
                st.transition,
                st.step_linearization,
                r.modes[k],
                r.time(k),
                r.dt,
                &r.xs[k],
                &r.us[k],
                &r.events[k],
                a,
                b,
                if want_pre { Some(pre) } else { None },
            );
        };
        let workers = self.pool.as_deref().map_or(1, |p| p.current_num_threads()).min(self.slots.len());
        match self.pool.as_deref() {
            Some(pool) if workers >= 2 && n >= 2 => {
                use rayon::prelude::*;
                let chunk = n.div_ceil(workers);
                let (a, b, pre, slots) = (&mut self.a, &mut self.b, &mut self.pre_maps, &mut self.slots[..workers]);
                pool.install(|| {
                    a.par_chunks_mut(chunk).zip(b.par_chunks_mut(chunk)).zip(pre.par_chunks_mut(chunk)).zip(slots.par_iter_mut()).enumerate().for_each(
                        |(c, (((ac, bc), pc), slot))| {
                            for j in 0..ac.len() {
                                one(&mut slot.policy_scratch.data, c * chunk + j, &mut ac[j], &mut bc[j], &mut pc[j]);
                            }
                        },
                    );
                });
            }
            _ => {
                for k in 0..n {
                    one(&mut self.data, k, &mut self.a[k], &mut self.b[k], &mut self.pre_maps[k]);
                }
            }
        }
    }
}
