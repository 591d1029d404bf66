//! The line search over closed-loop rollouts (eq. 18-21, IV-B).
//!
//! Every candidate is a policy û = u + α·u_ff + K (x̂ ⊖ x) rolled out by the solver's
//! [`BatchRollout`] engine and scored by the cost afterwards. Acceptance is the same for both
//! modes: for α > 0 the actual reduction must be at least `accept_ratio` times the expected
//! δJ(α) (eq. 21 with the α²/2 erratum); α = 0 and the reference candidate have no expected
//! reduction and are accepted when they lower the cost at all.
//!
//! * **Backtracking** (serial): α = α₀, α₀·f, … one at a time, stop at the first accepted;
//!   the time budget and cancellation are checked between tries.
//! * **Parallel**: one batch of all candidates — the `max_tries` step sizes, α = 0 and the MPC
//!   reference with its precomputed gains — on the solver's thread pool; the winner is the
//!   best (or, selectably, the first) accepted candidate, ties going to the earlier one. Since
//!   each rollout depends only on its own slot, the outcome is bit-identical for any number
//!   of threads, and `FirstAccepted` over the same step sizes returns exactly what
//!   backtracking returns.
//!
//! With [`super::settings::LineSearchSettings::early_stop`] and a cost of non-negative terms,
//! each candidate carries the most it may cost and still pass the test ([`acceptance_limit`]);
//! its engine may abandon it there ([`crate::rollout::budget`]). Only rejected candidates are
//! abandoned, so the outcome is the same.

use super::backward::ExpectedReduction;
use super::forward::rollout_cost;
use super::settings::LineSearchSelection;
use super::{CandidateOutcome, SolveStatus, Solver};
use crate::cost::Cost;
use crate::rollout::{BatchRollout, Candidate, CostBudget, CostOf, LinearPolicy, RolloutError, RolloutSpec};
use crate::system::HybridSystem;
use std::time::Instant;

/// What one line search decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LineSearchOutcome {
    /// The rollout in `slot` (of candidate `candidate`) is the new iterate.
    Accepted {
        /// Slot holding the winner.
        slot: usize,
        /// The winner.
        candidate: Candidate,
    },
    /// No candidate was accepted.
    Rejected,
    /// The budget ran out or the solve was cancelled between serial tries.
    Interrupted(SolveStatus),
}

/// The acceptance test shared by both modes.
pub fn accepts(reference_cost: f64, cost: f64, expected: f64, accept_ratio: f64) -> bool {
    let actual = reference_cost - cost;
    cost.is_finite() && if expected > 0.0 { actual / expected >= accept_ratio } else { actual > 0.0 }
}

/// A cost above which [`accepts`] rejects: J₀ − ratio·expected (J₀ when nothing is expected),
/// raised by a relative 1e-9 so that rounding can never abandon a candidate the test would
/// accept. Not finite (never abandon) when J₀ or the expectation is not.
pub fn acceptance_limit(reference_cost: f64, expected: f64, accept_ratio: f64) -> f64 {
    let drop = if expected > 0.0 { accept_ratio * expected } else { 0.0 };
    let limit = reference_cost - drop;
    limit + 1e-9 * (reference_cost.abs() + drop.abs()) + f64::MIN_POSITIVE
}

/// The reduction the backward pass expects of a candidate, −δJ(α) (0 for the reference).
pub fn candidate_expected(red: &ExpectedReduction, candidate: Candidate) -> f64 {
    match candidate {
        Candidate::Step(a) => -red.at(a),
        Candidate::Reference => 0.0,
    }
}

impl<S, C, const NX: usize, const NDX: usize, const NU: usize, R> Solver<S, C, NX, NDX, NU, R>
where
    S: HybridSystem<NX, NDX, NU> + Sync,
    C: Cost<S::Mode, NX, NDX, NU> + Sync,
    R: BatchRollout<S::Mode, NX, NDX, NU>,
{
    /// Serial backtracking on α through [`BatchRollout::rollout`], into slot 0.
    pub(super) fn line_search_backtracking(&mut self, red: &ExpectedReduction, start: Instant) -> LineSearchOutcome {
        let st = self.settings;
        let ls = st.line_search;
        self.generation += 1;
        let tag = 2 * self.generation;
        let spec = RolloutSpec { t0: self.reference.traj.t0, dt: self.reference.traj.dt, substeps: st.substeps.max(1), x0: self.x0, mode0: self.mode0 };
        let mut alpha = ls.alpha_init;
        for _ in 0..ls.max_tries {
            if let Some(status) = self.interruption(start) {
                return LineSearchOutcome::Interrupted(status);
            }
            let expected = -red.at(alpha);
            let scorer = CostOf::<C, NDX>(&self.cost);
            let limit = acceptance_limit(self.reference.traj.cost, expected, ls.accept_ratio);
            let budget = (self.early_stop() && limit.is_finite()).then_some(CostBudget { cost: &scorer, limit });
            let policy = LinearPolicy {
                system: &self.system,
                integrator: &st.integrator,
                rule: st.extension,
                traj: &self.reference.traj,
                gains: &self.gains,
                alpha,
                tag,
                budget,
            };
            let slot = &mut self.slots[0];
            slot.status = self.rollout.rollout(&spec, &policy, &mut slot.policy_scratch, &mut slot.workspace, &mut slot.buffer);
            let cost = if slot.status.is_ok() { rollout_cost(&self.cost, &mut slot.buffer) } else { f64::NAN };
            let accepted = slot.status.is_ok() && accepts(self.reference.traj.cost, cost, expected, ls.accept_ratio);
            self.line_search_log.push(CandidateOutcome { candidate: Candidate::Step(alpha), cost, expected, accepted });
            self.line_search_log.abandoned += usize::from(matches!(slot.status, Err(RolloutError::OverBudget { .. })));
            if accepted {
                return LineSearchOutcome::Accepted { slot: 0, candidate: Candidate::Step(alpha) };
            }
            alpha *= ls.alpha_factor;
        }
        LineSearchOutcome::Rejected
    }

    /// Fills the candidate list of a parallel line search, in tie-break order: the step sizes
    /// α₀·fⁱ for i in `steps` (largest first), then (with `extras`) α = 0 and the reference.
    pub(super) fn build_candidates(&mut self, steps: std::ops::Range<usize>, extras: bool) {
        let ls = self.settings.line_search;
        self.candidates.clear();
        self.append_step_candidates(steps);
        if extras && ls.include_zero_step {
            self.candidates.push(Candidate::Step(0.0));
        }
        if extras && ls.include_reference && self.reference_candidate.enabled {
            self.candidates.push(Candidate::Reference);
        }
    }

    /// One parallel batch through [`BatchRollout::rollout_batch`], then the selection. With
    /// `first_batch` set, the first batch holds only the largest step sizes (with α = 0 and the
    /// reference); the smaller ones are rolled out (into the next slots) unless the first batch
    /// accepted a step α > 0, and the winner is then the best accepted over both batches. An accepted
    /// α = 0 or reference alone does not end the search: it keeps (or restores) a policy the
    /// solver already has, where a small step may still descend. A walking MPC solve that
    /// stopped there repeated its iterate for half of its iterations (planner/README.md).
    pub(super) fn line_search_parallel(&mut self, red: &ExpectedReduction) -> LineSearchOutcome {
        let ls = self.settings.line_search;
        let staged = ls.first_batch > 0 && ls.first_batch < ls.max_tries;
        let first = if staged { ls.first_batch } else { ls.max_tries };
        self.build_candidates(0..first, true);
        let (mut best, stepped) = self.roll_out_and_select(red, 0, None);
        if staged && !stepped {
            let from = self.candidates.len();
            self.append_step_candidates(first..ls.max_tries);
            best = self.roll_out_and_select(red, from, best).0;
        }
        match best {
            Some((slot, _)) => LineSearchOutcome::Accepted { slot, candidate: self.candidates[slot] },
            None => LineSearchOutcome::Rejected,
        }
    }

    /// Appends the step sizes α₀·fⁱ for i in `steps` to the candidate list (α by repeated
    /// multiplication, exactly as serial backtracking forms it).
    fn append_step_candidates(&mut self, steps: std::ops::Range<usize>) {
        let ls = self.settings.line_search;
        let mut alpha = ls.alpha_init;
        for i in 0..steps.end {
            if i >= steps.start {
                self.candidates.push(Candidate::Step(alpha));
            }
            alpha *= ls.alpha_factor;
        }
    }

    /// Rolls out `self.candidates[from..]` into slots `from..` and returns the best accepted
    /// candidate among them and `best` (slot, cost), ties going to the earlier one, and whether
    /// a step α > 0 among them was accepted.
    fn roll_out_and_select(&mut self, red: &ExpectedReduction, from: usize, mut best: Option<(usize, f64)>) -> (Option<(usize, f64)>, bool) {
        let ls = self.settings.line_search;
        let mut stepped = false;
        self.ensure_slots(self.candidates.len());
        self.rollout_candidates_from(from, Some(red));
        for i in from..self.candidates.len() {
            let candidate = self.candidates[i];
            let expected = candidate_expected(red, candidate);
            let slot = &mut self.slots[i];
            if slot.status.is_err() {
                self.line_search_log.push(CandidateOutcome { candidate, cost: f64::NAN, expected, accepted: false });
                self.line_search_log.abandoned += usize::from(matches!(slot.status, Err(RolloutError::OverBudget { .. })));
                continue;
            }
            let c = rollout_cost(&self.cost, &mut slot.buffer);
            let accepted = accepts(self.reference.traj.cost, c, expected, ls.accept_ratio);
            self.line_search_log.push(CandidateOutcome { candidate, cost: c, expected, accepted });
            stepped |= accepted && matches!(candidate, Candidate::Step(a) if a > 0.0);
            if accepted && best.is_none_or(|(_, b)| c < b) {
                best = Some((i, c));
                if ls.selection == LineSearchSelection::FirstAccepted {
                    break;
                }
            }
        }
        (best, stepped)
    }

    /// The candidates of the last parallel line search or warm start, in order.
    pub fn last_candidates(&self) -> &[Candidate] {
        &self.candidates
    }
}
