//! The Hybrid iLQR solver (paper III-E).
//!
//! 1. Roll out the seed (event-driven) to get the reference trajectory and its mode sequence.
//! 2. Linearise every step ([`linearize`]) and run the hybrid backward pass ([`backward`]).
//! 3. Split the reference into hybrid segments for the extensions ([`extension`]).
//! 4. Line search ([`line_search`]): closed-loop rollouts of the step sizes α through the
//!    [`crate::rollout::BatchRollout`] engine, serial backtracking or one parallel batch
//!    (IV-B); a step is accepted when the actual reduction is at least `accept_ratio` times the
//!    expected one; on failure raise μ and go back to 2.
//! 5. Repeat until |δJ| ≤ tol (unregularised), the iteration cap, the time budget or an
//!    explicit cancellation ([`realtime`]).
//!
//! Every buffer is sized in [`Solver::new`]; the iteration loop does not allocate (the
//! extension caches and event lists are reserved to their maximum size up front). For
//! receding-horizon use, [`Solver::shift_horizon`] rotates the buffers and
//! [`Solver::solve_warm`] restarts from a new state with the previous solution's feedback
//! policy (see [`crate::mpc`]).

pub mod backward;
pub mod extension;
pub mod forward;
mod hilqr;
pub mod line_search;
pub mod linearize;
pub mod realtime;
pub mod settings;

pub use self::hilqr::{ReferenceCandidate, Solver};
pub use realtime::{channel_callback, CancelReason, CancelToken, ImprovedIterate, IterateCallback, IterateMessage};

pub use backward::{ExpectedReduction, Gains};
pub use extension::{Extensions, ReferenceSource, Segment};
pub use settings::{ExtensionRule, LineSearchMode, LineSearchSelection, LineSearchSettings, RegularizationSettings, SolverSettings, StepLinearization};

use crate::rollout::Candidate;
use crate::trajectory::Trajectory;
use std::time::Duration;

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
    /// Cancelled by an explicit request ([`CancelToken::cancel`]); the best iterate is kept.
    Cancelled,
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
    pub(crate) fn from_trajectory<const NX: usize, const NU: usize>(t: &Trajectory<M, NX, NU>) -> Self {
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

/// One candidate a line search rolled out and scored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateOutcome {
    /// The candidate.
    pub candidate: Candidate,
    /// Its cost J; NaN when its rollout failed or was abandoned over its cost budget.
    pub cost: f64,
    /// The reduction the backward pass expected of it, −δJ(α) (0 for α = 0 and the reference).
    pub expected: f64,
    /// Whether it passed the acceptance test (it may still lose to a cheaper one).
    pub accepted: bool,
}

/// The candidates of one iteration's line search in the order they were scored: the cost
/// against step size of the paper's Fig. 2. Fixed size (the first 16 are kept), so that
/// recording it allocates nothing.
#[derive(Clone, Copy, Debug)]
pub struct LineSearchRecord {
    entries: [CandidateOutcome; 16],
    len: usize,
    /// Candidates scored (may exceed the 16 stored).
    pub scored: usize,
    /// Of those, rollouts abandoned over their cost budget (rejected, cost NaN).
    pub abandoned: usize,
}

impl LineSearchRecord {
    /// No candidate (the seed, a converged iteration).
    pub const EMPTY: Self = Self {
        entries: [CandidateOutcome { candidate: Candidate::Reference, cost: f64::NAN, expected: 0.0, accepted: false }; 16],
        len: 0,
        scored: 0,
        abandoned: 0,
    };

    pub(crate) fn push(&mut self, outcome: CandidateOutcome) {
        self.scored += 1;
        if self.len < self.entries.len() {
            self.entries[self.len] = outcome;
            self.len += 1;
        }
    }

    /// The stored candidates.
    pub fn as_slice(&self) -> &[CandidateOutcome] {
        &self.entries[..self.len]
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
    /// Accepted step size (0 when nothing was accepted, or the reference won).
    pub alpha: f64,
    /// The accepted line-search candidate (`None`: nothing accepted, or the seed).
    pub candidate: Option<Candidate>,
    /// Regularisation μ used by the accepted backward pass.
    pub mu: f64,
    /// Mode sequence of the iterate.
    pub modes: ModeSequence<M>,
    /// What this iteration's line search rolled out (empty for the seed and at convergence).
    pub line_search: LineSearchRecord,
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
    /// [`crate::integrator::StepMethod::Exact`] was requested but the system has no exact flow.
    #[error("the system provides no exact flow")]
    NoExactFlow,
    /// Invalid settings.
    #[error("invalid settings: {0}")]
    Settings(&'static str),
    /// Q_uu + μI stayed indefinite up to μ_max (in [`Solver::compute_gains`]).
    #[error("Q_uu not positive definite at knot {knot} up to the largest regularisation")]
    NotPositiveDefinite {
        /// The knot.
        knot: usize,
    },
}
