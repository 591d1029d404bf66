//! The closed-loop policy of the forward pass (eq. 19 with its erratum, III-D):
//! û = u_g + α·u_ff,g + K_g (x̂ ⊖ x), where (x̂, g) come from the base trajectory at the knot, or
//! from the hybrid extension the [`ExtensionRule`] picks when the rollout's mode or transition
//! count differs from the base's. Rollout engines evaluate it at every substep.

use super::budget::{BatchBudget, CostBudget};
use crate::integrator::IntegratorSettings;
use crate::solver::backward::Gains;
use crate::solver::extension::{Extensions, ReferenceSource};
use crate::solver::settings::ExtensionRule;
use crate::system::{HybridSystem, Input, State};
use crate::trajectory::Trajectory;

/// What one rollout of the line search follows.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Candidate {
    /// The current iterate with the new gains and step size α (α = 0: feedback only).
    Step(f64),
    /// The MPC target (reference) trajectory with its precomputed gain schedule, α = 0 (IV-B).
    Reference,
}

/// What a rollout engine tells the policy at one substep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolicyQuery<M, const NX: usize> {
    /// Knot k (0..N).
    pub knot: usize,
    /// Substep j of the knot (0..substeps).
    pub substep: usize,
    /// Substeps per knot.
    pub substeps: usize,
    /// Time (s).
    pub t: f64,
    /// Current state.
    pub x: State<NX>,
    /// Current mode (contact mask).
    pub mode: M,
    /// Events so far in this rollout.
    pub transitions: usize,
}

/// Per-rollout scratch of a [`LinearPolicy`]: the system's data (for extension flows, and for
/// an event-driven engine's own integration) and the extension caches. Allocated once.
#[derive(Debug)]
pub struct PolicyScratch<M, D, const NX: usize> {
    /// The system's scratch data.
    pub data: D,
    ext: Extensions<M, NX>,
    tag: Option<u64>,
    extensions_ok: bool,
}

impl<M: Copy + PartialEq, D, const NX: usize> PolicyScratch<M, D, NX> {
    /// Scratch for base trajectories of up to `max_segments` hybrid segments over `n` steps.
    pub fn new(data: D, max_segments: usize, n: usize) -> Self {
        Self { data, ext: Extensions::new(max_segments, n), tag: None, extensions_ok: false }
    }
}

/// The forward-pass policy of one line-search candidate.
pub struct LinearPolicy<'a, S, const NX: usize, const NDX: usize, const NU: usize>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// The solver's model (differences on the manifold, extension flows).
    pub system: &'a S,
    /// Integrator settings for extension flows (and for an event-driven engine).
    pub integrator: &'a IntegratorSettings,
    /// Extension rule on a mode mismatch.
    pub rule: ExtensionRule,
    /// The base trajectory (x_k, u_k, modes, events).
    pub traj: &'a Trajectory<S::Mode, NX, NU>,
    /// Gains (K_k, u_ff,k) along the base.
    pub gains: &'a Gains<NDX, NU>,
    /// Step size α.
    pub alpha: f64,
    /// Identifies (base, version): scratch built for another tag is rebuilt by [`Self::begin`].
    pub tag: u64,
    /// The most this candidate's rollout may cost before it is abandoned (`None`: no limit).
    pub budget: Option<CostBudget<'a, S::Mode, NX, NU>>,
}

impl<S, const NX: usize, const NDX: usize, const NU: usize> LinearPolicy<'_, S, NX, NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// Prepares `scratch` for this policy's base (splits it into hybrid segments once per tag).
    pub fn begin(&self, scratch: &mut PolicyScratch<S::Mode, S::Data, NX>) {
        if scratch.tag != Some(self.tag) {
            scratch.extensions_ok = scratch.ext.rebuild(self.traj);
            scratch.tag = Some(self.tag);
        }
    }

    /// û at one substep. The base's recorded substep state and input are used when the base
    /// has a [`crate::trajectory::SubstepTrace`] for this substep count and was in the
    /// rollout's mode at that substep (with step k's gains, also after an event inside step k);
    /// otherwise the base state is interpolated on the manifold along the base's own step when
    /// that step has no event and no extension is in use, or the knot's (or the extension's)
    /// state is held.
    pub fn input(&self, scratch: &mut PolicyScratch<S::Mode, S::Data, NX>, q: &PolicyQuery<S::Mode, NX>) -> Input<NU> {
        self.evaluate(scratch, q).u
    }

    /// [`LinearPolicy::input`] with what it was made of: the reference state x̂ the feedback
    /// acted on and the knot whose input and gains were used. An engine that splits the law
    /// the way the plant does (a motor board's diagonal PD around x̂ plus a feedforward) needs
    /// both; the gain itself is `self.gains.K[gain_knot]`.
    pub fn evaluate(&self, scratch: &mut PolicyScratch<S::Mode, S::Data, NX>, q: &PolicyQuery<S::Mode, NX>) -> PolicyOutput<NX, NU> {
        let n = self.traj.horizon();
        let k = q.knot.min(n - 1);
        let rule = if scratch.extensions_ok { self.rule } else { ExtensionRule::None };
        let src = scratch.ext.source(rule, self.traj, k, q.mode, q.transitions);
        let g = scratch.ext.gain_knot(src, k, n);
        // The base's own substep, where the rollout is in the mode the base was in there:
        // what the base's rollout did. Also after an event inside step k, which the by-mode
        // rule would otherwise follow on an extension: the base's substeps there are what its
        // α = 0 rollout must reproduce, and step k's input (u_k + α·u_ff,k + K_k δx) is what
        // the backward pass linearised over the whole step.
        let traced = if q.substeps == self.traj.trace.substeps { self.traj.trace.at(k, q.substep, &self.traj.xs[k], q.mode) } else { None };
        let g = if traced.is_some() { k } else { g };
        let (x_ref, x_ref_next, u_base) = match traced {
            Some((x, u)) => {
                // The base's next substep whatever its mode there: across an event inside the
                // substep that is the post-event state the base's rollout reached.
                let next = self.traj.trace.state(k, q.substep + 1).unwrap_or(&self.traj.xs[k + 1]);
                (*x, *next, *u)
            }
            None => {
                let x_knot = scratch.ext.state(self.system, &mut scratch.data, self.integrator, self.traj, src, k);
                if q.substeps > 1 && src == ReferenceSource::Knot && self.traj.events[k].is_empty() {
                    let d = self.system.difference(&x_knot, &self.traj.xs[k + 1]);
                    let at = |j: usize| if j == 0 { x_knot } else { self.system.integrate(&x_knot, &(d * (j as f64 / q.substeps as f64))) };
                    (at(q.substep), at(q.substep + 1), self.traj.us[g])
                } else {
                    (x_knot, x_knot, self.traj.us[g])
                }
            }
        };
        let u = u_base + self.gains.k[g] * self.alpha + self.gains.K[g] * self.system.difference(&x_ref, &q.x);
        PolicyOutput { u, x_ref, x_ref_next, gain_knot: g }
    }
}

/// One evaluation of a [`LinearPolicy`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolicyOutput<const NX: usize, const NU: usize> {
    /// û = u_g + α·u_ff,g + K_g (x̂ ⊖ x).
    pub u: Input<NU>,
    /// The reference state x̂ (the base's knot, its interpolation, or an extension state).
    pub x_ref: State<NX>,
    /// The reference one substep later (the base's next substep or the interpolation there; x̂
    /// itself where a knot or an extension state is held). A motor board that evaluates its PD
    /// at the end of a substep gets this as its target, so that along the base it adds nothing.
    pub x_ref_next: State<NX>,
    /// The knot g whose input and gains were applied.
    pub gain_knot: usize,
}

/// All candidates of one line search: the current iterate (with the gains of the last
/// backward pass) and, optionally, the MPC reference with its precomputed gains.
pub struct PolicyBatch<'a, S, const NX: usize, const NDX: usize, const NU: usize>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// The solver's model.
    pub system: &'a S,
    /// Integrator settings for extension flows.
    pub integrator: &'a IntegratorSettings,
    /// Extension rule.
    pub rule: ExtensionRule,
    /// (trajectory, gains, tag) of the current iterate.
    pub iterate: (&'a Trajectory<S::Mode, NX, NU>, &'a Gains<NDX, NU>, u64),
    /// (trajectory, gains, tag) of the reference, if it is a candidate.
    pub reference: Option<(&'a Trajectory<S::Mode, NX, NU>, &'a Gains<NDX, NU>, u64)>,
    /// The candidates, in order (the order is the tie-break).
    pub candidates: &'a [Candidate],
    /// Per-candidate cost budgets (`None`: every candidate is rolled out to the end).
    pub budget: Option<BatchBudget<'a, S::Mode, NX, NU>>,
}

impl<'a, S, const NX: usize, const NDX: usize, const NU: usize> PolicyBatch<'a, S, NX, NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// Number of candidates.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }
    /// True when there is no candidate.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }
    /// The policy of candidate i. A `Reference` candidate without a reference falls back to
    /// the iterate at α = 0.
    pub fn policy(&self, i: usize) -> LinearPolicy<'a, S, NX, NDX, NU> {
        let (traj, gains, tag, alpha) = match (self.candidates[i], self.reference) {
            (Candidate::Step(a), _) => (self.iterate.0, self.iterate.1, self.iterate.2, a),
            (Candidate::Reference, Some((t, g, tag))) => (t, g, tag, 0.0),
            (Candidate::Reference, None) => (self.iterate.0, self.iterate.1, self.iterate.2, 0.0),
        };
        let budget = self.budget.and_then(|b| b.of(i));
        LinearPolicy { system: self.system, integrator: self.integrator, rule: self.rule, traj, gains, alpha, tag, budget }
    }
}
