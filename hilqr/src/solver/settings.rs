//! Solver settings: one struct with public fields, each documented with its default.

use crate::integrator::IntegratorSettings;
use crate::saltation::TransitionLinearization;
use std::time::Duration;

/// How a step that contains an event is linearised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StepLinearization {
    /// The paper's choice (eq. 27-28): the event is placed at the end of the step,
    /// A = Ξ·f_x, B = Ξ·f_u with f the pre-event mode's step over the whole Δ. Default.
    EventAtEnd,
    /// The exact composition Φ_post(Δ − τ)·Ξ·Φ_pre(τ), including the input term Ξ_u.
    Exact,
}

/// How the forward pass picks the reference (state, input, gains) on a mode mismatch (III-D).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ExtensionRule {
    /// No extension: always knot k of the reference (the paper's "No Ext." row).
    None,
    /// Compare transition counts: a candidate with fewer transitions than the reference at
    /// knot k follows the forward extension of its own segment, one with more follows the
    /// backward extension of the segment it is in. Default.
    BySegment,
    /// Compare modes: on a mismatch follow the reference segment of the candidate's mode that
    /// is nearest in time — an earlier one forward-extended (lagging), a later one
    /// backward-extended (leading).
    ByMode,
    /// [`ExtensionRule::ByMode`], but only for a segment whose end (forward) or start
    /// (backward) lies within `window_ms` of the knot; farther mismatches follow the knot
    /// itself. For time-stepping rollouts whose per-foot events and chatter make transition
    /// counts meaningless (so [`ExtensionRule::BySegment`] breaks), and whose mode can differ
    /// from the base's for long stretches after a perturbation, where holding an extension for
    /// seconds would be worse than no extension.
    ByModeWithin {
        /// The window, ms.
        window_ms: u32,
    },
}

/// How the step sizes of one iteration are tried.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LineSearchMode {
    /// Serial backtracking: α = α₀, α₀·f, α₀·f², … one rollout at a time, stopping at the first
    /// accepted α (the Sec. V setting). Default.
    Backtracking,
    /// Parallel line search (IV-B): all candidates (the `max_tries` step sizes, α = 0 and the
    /// MPC reference with its gains) rolled out at once through the
    /// [`crate::rollout::BatchRollout`] engine on the solver's thread pool; the
    /// [`LineSearchSelection`] picks the winner. Results do not depend on the thread count.
    Parallel,
}

/// Which accepted candidate of a parallel line search wins.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LineSearchSelection {
    /// The lowest cost among the accepted candidates; ties go to the earliest candidate.
    /// Default.
    BestAccepted,
    /// The earliest accepted candidate: exactly what serial backtracking returns over the same
    /// step sizes.
    FirstAccepted,
}

/// Line search on the ratio of actual to expected reduction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LineSearchSettings {
    /// First step size. Default 1.
    pub alpha_init: f64,
    /// Factor between tries. Default 0.5.
    pub alpha_factor: f64,
    /// Number of step sizes α₀·fⁱ tried (serially, or as one parallel batch) before giving up
    /// on this regularisation. Default 12.
    pub max_tries: usize,
    /// Accept when actual / expected reduction ≥ this. Default 0.1 (as the authors' code).
    /// α = 0 and the reference candidate have no expected reduction: they are accepted when
    /// they lower the cost at all.
    pub accept_ratio: f64,
    /// Serial backtracking (default) or the parallel batch.
    pub mode: LineSearchMode,
    /// Winner of a parallel batch. Default [`LineSearchSelection::BestAccepted`].
    pub selection: LineSearchSelection,
    /// Parallel mode: add α = 0 (the iterate's own feedback policy) to the batch. Default true.
    pub include_zero_step: bool,
    /// Parallel mode: add the MPC reference with its precomputed gains when the solver has one
    /// ([`crate::Solver::reference_candidate_mut`]). Default true.
    pub include_reference: bool,
    /// Parallel mode: when in 1..`max_tries`, the first batch rolls out only this many step
    /// sizes (largest first, with α = 0 and the reference), the rest only when it accepts
    /// nothing. 0 (default): one batch of everything (the paper's IV-B). The winner can differ
    /// from the one-batch search (a smaller α that would have scored better is not tried when a
    /// larger one is accepted); the result still does not depend on the thread count.
    pub first_batch: usize,
    /// Stop a candidate's rollout once its partial cost shows it cannot be accepted, when the
    /// cost says its terms are non-negative ([`crate::Cost::terms_are_nonnegative`],
    /// [`crate::rollout::budget`]). The accepted candidate and the iterates are the same bits
    /// either way; only the costs recorded for rejected candidates are lost (NaN). Default true;
    /// off to plot every candidate's cost (the paper's Fig. 2).
    #[serde(default = "early_stop_default")]
    pub early_stop: bool,
    /// Roll the MPC reference candidate out once per solve: its policy and start state do not
    /// change between the iterations of a solve, so after one complete rollout (the warm start's,
    /// or the first line search's) later line searches copy that rollout and rescore it under the
    /// cost of the moment. The same bits as rolling it out each time; a rollout abandoned by
    /// [`LineSearchSettings::early_stop`] is not kept. Default true.
    #[serde(default = "early_stop_default")]
    pub reuse_reference_rollout: bool,
}

fn early_stop_default() -> bool {
    true
}

impl Default for LineSearchSettings {
    fn default() -> Self {
        Self {
            alpha_init: 1.0,
            alpha_factor: 0.5,
            max_tries: 12,
            accept_ratio: 0.1,
            mode: LineSearchMode::Backtracking,
            selection: LineSearchSelection::BestAccepted,
            include_zero_step: true,
            include_reference: true,
            first_batch: 0,
            early_stop: true,
            reuse_reference_rollout: true,
        }
    }
}

impl LineSearchSettings {
    /// The parallel line search (IV-B) with `step_sizes` step sizes α = 1, ½, ¼, … plus α = 0
    /// and the reference.
    pub fn parallel(step_sizes: usize) -> Self {
        Self { max_tries: step_sizes, mode: LineSearchMode::Parallel, ..Self::default() }
    }
}

/// Levenberg-Marquardt regularisation μI on Q_uu with the schedule of Tassa et al. [20].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RegularizationSettings {
    /// μ at the first iteration. Default 0.
    pub mu_init: f64,
    /// Smallest non-zero μ; below it μ is set to 0. Default 1e-6.
    pub mu_min: f64,
    /// Largest μ; past it the solve stops. Default 1e10.
    pub mu_max: f64,
    /// Growth factor Δ₀ of the schedule. Default 2.
    pub factor: f64,
}

impl Default for RegularizationSettings {
    fn default() -> Self {
        Self { mu_init: 0.0, mu_min: 1e-6, mu_max: 1e10, factor: 2.0 }
    }
}

/// All solver settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolverSettings {
    /// Ξ (default) or D_xR through transitions.
    pub transition: TransitionLinearization,
    /// Linearisation of steps with events. Default [`StepLinearization::EventAtEnd`].
    pub step_linearization: StepLinearization,
    /// Reference extension rule. Default [`ExtensionRule::BySegment`].
    pub extension: ExtensionRule,
    /// Event-driven integrator settings.
    pub integrator: IntegratorSettings,
    /// Converged when |δJ| (expected reduction at α = 1, without regularisation) ≤ this.
    /// Default 1e-3; set per problem.
    pub convergence_tol: f64,
    /// Iteration cap. Default 200.
    pub max_iterations: usize,
    /// Wall-clock budget per solve (`None`: unlimited). Checked before every iteration and
    /// between backtracking tries; the solve then ends with its best iterate
    /// ([`crate::SolveStatus::TimeBudget`]). The MPC sets 0.25 s (IV-D).
    pub time_budget: Option<Duration>,
    /// Substeps per knot of the line-search rollouts (the policy is re-evaluated at every
    /// substep; see [`crate::rollout::RolloutSpec`]). Default 1, which the backward pass's
    /// one-input-per-knot model matches exactly.
    pub substeps: usize,
    /// Line search.
    pub line_search: LineSearchSettings,
    /// Regularisation.
    pub regularization: RegularizationSettings,
    /// Most hybrid segments a reference may have for extensions (buffers are sized once).
    /// Default 64.
    pub max_segments: usize,
    /// End the solve at the first line search that accepts nothing
    /// ([`crate::SolveStatus::LineSearchFailed`], the iterate and the gains of that iteration's
    /// backward pass), instead of raising μ and trying again up to `mu_max`. For an MPC whose
    /// next solve starts from this one: on the A1's trot a line search after a rejected one
    /// accepted nothing in 157 of 157 cases (planner_process `gait_solve_time`), so the retries
    /// cost whole line searches for nothing. Default false.
    #[serde(default)]
    pub stop_on_rejection: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            transition: TransitionLinearization::Saltation,
            step_linearization: StepLinearization::EventAtEnd,
            extension: ExtensionRule::BySegment,
            integrator: IntegratorSettings::default(),
            convergence_tol: 1e-3,
            max_iterations: 200,
            time_budget: None,
            substeps: 1,
            line_search: LineSearchSettings::default(),
            regularization: RegularizationSettings::default(),
            max_segments: 64,
            stop_on_rejection: false,
        }
    }
}
