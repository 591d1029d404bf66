//! The Hybrid iLQR solver (paper III-E).
//!
//! 1. Roll out the seed (event-driven) to get the reference trajectory and its mode sequence.
//! 2. Linearise every step ([`linearize`]) and run the hybrid backward pass ([`backward`]).
//! 3. Split the reference into hybrid segments for the extensions ([`extension`]).
//! 4. Forward pass with backtracking on α ([`forward`]), accepted when the actual reduction is
//!    at least `accept_ratio` times the expected one; on failure raise μ and go back to 2.
//! 5. Repeat until |δJ| ≤ tol (unregularised), the iteration cap or the time budget.
//!
//! Every buffer is sized in [`Solver::new`]; the iteration loop does not allocate (the
//! extension caches and event lists are reserved to their maximum size up front).

pub mod backward;
pub mod extension;
pub mod forward;
pub mod linearize;
pub mod settings;

pub use backward::{ExpectedReduction, Gains};
pub use extension::{Extensions, ReferenceSource, Segment};
pub use settings::{ExtensionRule, LineSearchSettings, RegularizationSettings, SolverSettings, StepLinearization};

use crate::cost::Cost;
use crate::integrator::StepMethod;
use crate::system::{HybridSystem, Input, InputMatrix, State, TangentMatrix};
use crate::trajectory::Trajectory;
use linearize::{linearize_step, PreEventMap};
use std::time::{Duration, Instant};

/// How a solve ended. A solve always returns its best iterate; this says why it stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SolveStatus {
    /// |δJ| ≤ tolerance (unregularised expected reduction).
    Converged,
    /// The iteration cap was reached.
    IterationCap,
    /// The wall-clock budget ran out.
    TimeBudget,
    /// No step size reduced the cost even at the largest regularisation: a stall, typically
    /// because the backward pass's model (e.g. D_xR) does not match the hybrid flow.
    LineSearchFailed,
    /// Non-finite values, Q_uu not positive definite at μ_max, or the seed rollout failed.
    NumericalFailure,
}

/// Up to 16 modes of a mode sequence, stored inline so recording it does not allocate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeSequence<M> {
    modes: [M; 16],
    len: usize,
    /// Number of transitions (may exceed the 15 stored).
    pub transitions: usize,
}

impl<M: Copy> ModeSequence<M> {
    fn from_trajectory<const NX: usize, const NU: usize>(t: &Trajectory<M, NX, NU>) -> Self {
        let mut s = Self { modes: [t.modes[0]; 16], len: 1, transitions: 0 };
        for (_, e) in t.all_events() {
            s.transitions += 1;
            if s.len < 16 {
                s.modes[s.len] = e.to;
                s.len += 1;
            }
        }
        s
    }
    /// The stored modes (truncated to 16).
    pub fn as_slice(&self) -> &[M] {
        &self.modes[..self.len]
    }
}

/// One iteration's record.
#[derive(Clone, Copy, Debug)]
pub struct IterationRecord<M> {
    /// Iteration number (1-based; 0 is the seed).
    pub iteration: usize,
    /// Cost after the iteration.
    pub cost: f64,
    /// Unregularised expected reduction δJ(1) of the backward pass of this iteration.
    pub dj: f64,
    /// Accepted step size (0 when nothing was accepted).
    pub alpha: f64,
    /// Regularisation μ used by the accepted backward pass.
    pub mu: f64,
    /// Mode sequence of the iterate.
    pub modes: ModeSequence<M>,
    /// Wall time since the start of the solve.
    pub wall_time: Duration,
}

/// The outcome of a solve.
#[derive(Clone, Debug)]
pub struct SolveReport<M> {
    /// Why it stopped.
    pub status: SolveStatus,
    /// Iterations performed (backward passes that led to a forward pass or convergence).
    pub iterations: usize,
    /// Final cost J.
    pub cost: f64,
    /// Last unregularised |δJ|.
    pub dj: f64,
    /// Final μ.
    pub mu: f64,
    /// Wall time of the solve.
    pub solve_time: Duration,
    /// Per-iteration history (the seed is entry 0).
    pub history: Vec<IterationRecord<M>>,
}

/// Misuse of the solver (checked once, before any work).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// Horizon of zero steps or non-positive Δ.
    #[error("invalid horizon: n = {n}, dt = {dt}")]
    InvalidHorizon {
        /// Steps.
        n: usize,
        /// Knot interval.
        dt: f64,
    },
    /// The seed has the wrong length.
    #[error("seed has {got} inputs, the horizon needs {expected}")]
    SeedLength {
        /// Inputs given.
        got: usize,
        /// Inputs needed.
        expected: usize,
    },
    /// The initial state or seed is not finite.
    #[error("non-finite initial state or seed")]
    NonFinite,
    /// [`StepMethod::Exact`] was requested but the system has no exact flow.
    #[error("the system provides no exact flow")]
    NoExactFlow,
    /// Invalid settings.
    #[error("invalid settings: {0}")]
    Settings(&'static str),
}

/// Hybrid iLQR over a fixed horizon, generic over the system and the cost.
pub struct Solver<S, C, const NX: usize, const NDX: usize, const NU: usize>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// The system (immutable model).
    pub system: S,
    /// The objective.
    pub cost: C,
    /// Settings (may be changed between solves).
    pub settings: SolverSettings,
    data: S::Data,
    reference: Trajectory<S::Mode, NX, NU>,
    candidate: Trajectory<S::Mode, NX, NU>,
    gains: Gains<NDX, NU>,
    a: Vec<TangentMatrix<NDX>>,
    b: Vec<InputMatrix<NDX, NU>>,
    pre_maps: Vec<Vec<PreEventMap<NDX, NU>>>,
    ext: Extensions<S::Mode, NX>,
    history: Vec<IterationRecord<S::Mode>>,
    x0: State<NX>,
    mode0: S::Mode,
}

impl<S, C, const NX: usize, const NDX: usize, const NU: usize> Solver<S, C, NX, NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
    C: Cost<S::Mode, NX, NDX, NU>,
{
    /// Sizes every buffer for `n` steps of `dt` from `t0`. `mode` only initialises buffers.
    pub fn new(system: S, cost: C, settings: SolverSettings, t0: f64, dt: f64, n: usize, mode: S::Mode) -> Result<Self, SolverError> {
        if n == 0 || dt.is_nan() || dt <= 0.0 || !dt.is_finite() {
            return Err(SolverError::InvalidHorizon { n, dt });
        }
        if settings.line_search.max_tries == 0 || !(settings.line_search.alpha_factor > 0.0 && settings.line_search.alpha_factor < 1.0) {
            return Err(SolverError::Settings("line search needs max_tries ≥ 1 and 0 < alpha_factor < 1"));
        }
        if settings.max_segments < 1 || settings.integrator.max_events_per_step < 1 {
            return Err(SolverError::Settings("max_segments and max_events_per_step must be ≥ 1"));
        }
        let mut data = system.create_data();
        if settings.integrator.method == StepMethod::Exact
            && system.exact_flow(&mut data, mode, t0, &State::zeros(), &Input::zeros(), dt, None).is_none()
        {
            return Err(SolverError::NoExactFlow);
        }
        let me = settings.integrator.max_events_per_step;
        Ok(Self {
            data,
            reference: Trajectory::new(n, t0, dt, mode, me),
            candidate: Trajectory::new(n, t0, dt, mode, me),
            gains: Gains::new(n),
            a: vec![TangentMatrix::zeros(); n],
            b: vec![InputMatrix::zeros(); n],
            pre_maps: (0..n).map(|_| Vec::with_capacity(me)).collect(),
            ext: Extensions::new(settings.max_segments, n),
            history: Vec::with_capacity(settings.max_iterations + 1),
            x0: State::zeros(),
            mode0: mode,
            system,
            cost,
            settings,
        })
    }

    /// The current reference (after a solve: the solution).
    pub fn trajectory(&self) -> &Trajectory<S::Mode, NX, NU> {
        &self.reference
    }
    /// Mutable access to the reference (for warm starts that shift it).
    pub fn trajectory_mut(&mut self) -> &mut Trajectory<S::Mode, NX, NU> {
        &mut self.reference
    }
    /// The gains of the last backward pass.
    pub fn gains(&self) -> &Gains<NDX, NU> {
        &self.gains
    }
    /// Number of steps N.
    pub fn horizon(&self) -> usize {
        self.reference.horizon()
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
        self.x0 = *x0;
        self.mode0 = mode0;
        self.history.clear();
        let seeded = forward::rollout(&self.system, &mut self.data, &self.cost, &self.settings.integrator, x0, mode0, policy, &mut self.reference);
        if seeded.is_err() || !self.reference.cost.is_finite() {
            return Ok(self.report(SolveStatus::NumericalFailure, 0, f64::INFINITY, 0.0, start));
        }
        Ok(self.iterate(start))
    }

    /// Continues iterating from the current reference (warm start).
    pub fn resume(&mut self) -> SolveReport<S::Mode> {
        self.history.clear();
        self.iterate(Instant::now())
    }

    fn iterate(&mut self, start: Instant) -> SolveReport<S::Mode> {
        let st = self.settings;
        let reg = st.regularization;
        let mut mu = reg.mu_init;
        let mut mu_step = 1.0f64;
        let mut dj = f64::INFINITY;
        self.history.push(IterationRecord {
            iteration: 0,
            cost: self.reference.cost,
            dj: f64::NAN,
            alpha: 0.0,
            mu,
            modes: ModeSequence::from_trajectory(&self.reference),
            wall_time: start.elapsed(),
        });
        self.linearize_reference();
        let mut iteration = 0;
        loop {
            if iteration >= st.max_iterations {
                return self.report(SolveStatus::IterationCap, iteration, dj, mu, start);
            }
            if st.time_budget.is_some_and(|b| start.elapsed() >= b) {
                return self.report(SolveStatus::TimeBudget, iteration, dj, mu, start);
            }
            iteration += 1;
            // Backward pass, raising μ until Q_uu + μI is positive definite.
            let red = loop {
                match backward::backward_pass(&self.cost, &self.reference, &self.a, &self.b, &self.pre_maps, mu, &mut self.gains) {
                    Ok(r) => break Some(r),
                    Err(_) => {
                        mu_step = mu_step.max(1.0) * reg.factor;
                        mu = (mu * mu_step).max(reg.mu_min);
                        if mu > reg.mu_max {
                            break None;
                        }
                    }
                }
            };
            let Some(red) = red else {
                return self.report(SolveStatus::NumericalFailure, iteration, dj, mu, start);
            };
            dj = red.unregularized.abs();
            if !dj.is_finite() && red.unregularized != f64::NEG_INFINITY {
                return self.report(SolveStatus::NumericalFailure, iteration, dj, mu, start);
            }
            if dj <= st.convergence_tol {
                self.push_record(iteration, 0.0, dj, mu, start);
                return self.report(SolveStatus::Converged, iteration, dj, mu, start);
            }
            // Forward passes with backtracking.
            let extensions_ok = self.ext.rebuild(&self.reference);
            let rule = if extensions_ok { st.extension } else { ExtensionRule::None };
            let mut alpha = st.line_search.alpha_init;
            let mut accepted = false;
            for _ in 0..st.line_search.max_tries {
                let res = forward::forward_pass(
                    &self.system,
                    &mut self.data,
                    &self.cost,
                    &st.integrator,
                    rule,
                    &self.reference,
                    &self.gains,
                    &mut self.ext,
                    alpha,
                    &self.x0,
                    self.mode0,
                    &mut self.candidate,
                );
                if let Ok(c) = res {
                    let expected = -red.at(alpha);
                    let actual = self.reference.cost - c;
                    let ok = c.is_finite() && if expected > 0.0 { actual / expected >= st.line_search.accept_ratio } else { actual > 0.0 };
                    if ok {
                        accepted = true;
                        break;
                    }
                }
                alpha *= st.line_search.alpha_factor;
            }
            if accepted {
                std::mem::swap(&mut self.reference, &mut self.candidate);
                self.linearize_reference();
                // Decrease μ (Tassa et al.).
                mu_step = (mu_step / reg.factor).min(1.0 / reg.factor);
                mu = if mu * mu_step > reg.mu_min { mu * mu_step } else { 0.0 };
                self.push_record(iteration, alpha, dj, mu, start);
            } else {
                mu_step = mu_step.max(1.0) * reg.factor;
                mu = (mu * mu_step).max(reg.mu_min);
                self.push_record(iteration, 0.0, dj, mu, start);
                if mu > reg.mu_max {
                    return self.report(SolveStatus::LineSearchFailed, iteration, dj, mu, start);
                }
            }
        }
    }

    fn push_record(&mut self, iteration: usize, alpha: f64, dj: f64, mu: f64, start: Instant) {
        if self.history.len() < self.history.capacity() {
            self.history.push(IterationRecord {
                iteration,
                cost: self.reference.cost,
                dj,
                alpha,
                mu,
                modes: ModeSequence::from_trajectory(&self.reference),
                wall_time: start.elapsed(),
            });
        }
    }

    fn report(&self, status: SolveStatus, iterations: usize, dj: f64, mu: f64, start: Instant) -> SolveReport<S::Mode> {
        SolveReport { status, iterations, cost: self.reference.cost, dj, mu, solve_time: start.elapsed(), history: self.history.clone() }
    }

    fn linearize_reference(&mut self) {
        let r = &self.reference;
        let want_pre = self.cost.has_transition_cost();
        for k in 0..r.horizon() {
            linearize_step(
                &self.system,
                &mut self.data,
                &self.settings.integrator,
                self.settings.transition,
                self.settings.step_linearization,
                r.modes[k],
                r.time(k),
                r.dt,
                &r.xs[k],
                &r.us[k],
                &r.events[k],
                &mut self.a[k],
                &mut self.b[k],
                if want_pre { Some(&mut self.pre_maps[k]) } else { None },
            );
        }
    }
}
