//! Early termination of hopeless line-search candidates (planner.md §2).
//!
//! When every term of the cost is non-negative ([`Cost::terms_are_nonnegative`]), a rollout's
//! cost summed step by step only grows. Once the partial sum passes the most the acceptance test
//! allows ([`crate::solver::line_search::acceptance_limit`]), the candidate cannot be accepted
//! and its engine may stop simulating it: the rest of its rollout would be thrown away.
//!
//! A candidate's limit depends only on the iterate's cost and that candidate's own expected
//! reduction, never on the other slots of the batch, so a batch still gives the same bits, and
//! the same winner, on any number of threads; a stopped candidate is exactly one the line search
//! would have rejected after a full rollout.

use super::{RolloutBuffer, RolloutError};
use crate::cost::Cost;
use crate::integrator::Event;
use crate::system::{Input, State};

/// The cost of one step of a rollout, as [`crate::solver::forward::rollout_cost`] sums it.
pub trait StepCost<M, const NX: usize, const NU: usize>: Sync {
    /// Running cost at knot k (state x, input u, in `mode` after `transitions` events, with the
    /// step's mean contact forces) plus the transition costs of the step's events.
    #[allow(clippy::too_many_arguments)]
    fn step_cost(&self, k: usize, x: &State<NX>, u: &Input<NU>, mode: M, transitions: usize, forces: &[f64], events: &[Event<M, NX>]) -> f64;
}

/// A [`Cost`] seen as a [`StepCost`] (`NDX` is the cost's tangent dimension).
pub struct CostOf<'a, C, const NDX: usize>(pub &'a C);

impl<C, M, const NX: usize, const NDX: usize, const NU: usize> StepCost<M, NX, NU> for CostOf<'_, C, NDX>
where
    C: Cost<M, NX, NDX, NU> + Sync,
    M: Copy,
{
    fn step_cost(&self, k: usize, x: &State<NX>, u: &Input<NU>, mode: M, transitions: usize, forces: &[f64], events: &[Event<M, NX>]) -> f64 {
        let mut c = self.0.running_with_forces(k, x, u, mode, transitions, forces);
        if self.0.has_transition_cost() {
            for e in events {
                c += self.0.transition(e.from, e.to, e.t, &e.x_minus);
            }
        }
        c
    }
}

/// What one candidate may cost before its rollout is abandoned.
#[derive(Clone, Copy)]
pub struct CostBudget<'a, M, const NX: usize, const NU: usize> {
    /// The cost, step by step.
    pub cost: &'a dyn StepCost<M, NX, NU>,
    /// The limit: a rollout whose partial cost exceeds it is stopped.
    pub limit: f64,
}

impl<M: Copy, const NX: usize, const NU: usize> CostBudget<'_, M, NX, NU> {
    /// Adds the cost of step k of `out` (its knot state, input, mode and events are recorded;
    /// `forces` are the step's mean contact forces, empty for an engine without them) to
    /// `spent`, and fails with [`RolloutError::OverBudget`] once `spent` exceeds the limit.
    pub fn charge(&self, spent: &mut f64, out: &RolloutBuffer<M, NX, NU>, k: usize, forces: &[f64]) -> Result<(), RolloutError> {
        let t = &out.traj;
        *spent += self.cost.step_cost(k, &t.xs[k], &t.us[k], t.modes[k], t.transitions_before[k], forces, &t.events[k]);
        if *spent > self.limit {
            return Err(RolloutError::OverBudget { knot: k });
        }
        Ok(())
    }
}

/// The budgets of a batch: one limit per candidate, in the batch's order.
#[derive(Clone, Copy)]
pub struct BatchBudget<'a, M, const NX: usize, const NU: usize> {
    /// The cost, step by step.
    pub cost: &'a dyn StepCost<M, NX, NU>,
    /// Limit of candidate i (`f64::INFINITY`: never stopped).
    pub limits: &'a [f64],
}

impl<'a, M, const NX: usize, const NU: usize> BatchBudget<'a, M, NX, NU> {
    /// The budget of candidate i (none when its limit is not finite).
    pub fn of(&self, i: usize) -> Option<CostBudget<'a, M, NX, NU>> {
        self.limits.get(i).copied().filter(|l| l.is_finite()).map(|limit| CostBudget { cost: self.cost, limit })
    }
}
