//! The batch-rollout interface (paper IV-B): how the line search rolls out many closed-loop
//! policies from one start state at once.
//!
//! A rollout engine implements [`BatchRollout`]. The solver hands it
//! * a [`RolloutSpec`]: start time t₀, knot interval Δ, substeps per knot, start state and mode
//!   (the number of knots is the length of the output buffers);
//! * one [`LinearPolicy`] per rollout: û = u + α·u_ff + K (x̂ ⊖ x) with (x̂, u, K, u_ff) taken
//!   from the policy's base trajectory or its hybrid extension (III-D), evaluated by the engine
//!   at **every substep** from (knot, substep, state, mode, transitions so far) through
//!   [`LinearPolicy::input`];
//! * one preallocated [`RolloutSlot`] per rollout: the output [`RolloutBuffer`] (per knot the
//!   state, mode, applied input and, where the engine has them, mean contact forces; per step
//!   the events with their substep, x⁻ and x⁺ — the backward pass builds Ξ from them), the
//!   policy's scratch and the engine's own per-rollout workspace;
//! * the rayon pool to run on (`None`: the calling thread). The pool is passed in, never the
//!   global one, so that a planner can leave cores to the 1 kHz processes.
//!
//! Engines must be deterministic: the slot's result may depend only on the spec, the policy
//! and the slot, never on the thread that ran it. Then every thread count gives the same bits.
//! The provided [`BatchRollout::rollout_batch`] runs [`BatchRollout::rollout`] over the slots
//! in parallel (one task per slot); an engine that batches natively (SIMD over robots, a GPU)
//! overrides it.
//!
//! [`EventDrivenRollout`] is the default engine, over the event-driven integrator. A
//! time-stepping simulator implements the same trait: it reports a contact mask as the mode,
//! a contact change as an [`Event`] (x⁻ and x⁺ at the substep where the mask changed, `tau` the
//! offset from the knot) and its per-foot forces in [`RolloutBuffer::contact_force_mut`].
//!
//! ```
//! use hilqr::rollout::{BatchRollout, EventDrivenRollout, RolloutShape, RolloutSlot, RolloutSpec};
//! use hilqr::rollout::{Candidate, PolicyBatch, PolicyScratch};
//! use hilqr::solver::{ExtensionRule, Gains};
//! use hilqr::systems::{BallMode, BouncingBall};
//! use hilqr::{HybridSystem, IntegratorSettings, Trajectory};
//! use nalgebra::Vector2;
//!
//! let ball = BouncingBall::default();
//! let (n, dt) = (100, 0.01);
//! let mut reference = Trajectory::<BallMode, 2, 1>::new(n, 0.0, dt, BallMode::Falling, 4);
//! reference.recount_transitions();
//! let gains = Gains::<2, 1>::new(n); // zero gains: open loop on the reference inputs (0 N)
//! let shape = RolloutShape { knots: n, substeps: 1, max_events_per_step: 4, forces_per_knot: 0 };
//! let engine = EventDrivenRollout;
//! let mut slots: Vec<_> = (0..2)
//!     .map(|_| RolloutSlot::new(&shape, PolicyScratch::new(ball.create_data(), 8, n), BatchRollout::<BallMode, 2, 2, 1>::create_workspace(&engine, &shape), BallMode::Falling))
//!     .collect();
//! let integ = IntegratorSettings::default();
//! let candidates = [Candidate::Step(1.0), Candidate::Step(0.0)];
//! let batch = PolicyBatch { system: &ball, integrator: &integ, rule: ExtensionRule::BySegment,
//!     iterate: (&reference, &gains, 1), reference: None, candidates: &candidates, budget: None };
//! let spec = RolloutSpec { t0: 0.0, dt, substeps: 1, x0: Vector2::new(1.0, 0.0), mode0: BallMode::Falling };
//! engine.rollout_batch(None, &spec, &batch, &mut slots);
//! // Dropped from 1 m, the ball hits the ground at √(2/9.8) ≈ 0.452 s.
//! let (k, e) = slots[0].buffer.traj.all_events().next().unwrap();
//! assert_eq!(k, 45);
//! assert!((e.t - (2.0f64 / 9.8).sqrt()).abs() < 1e-9);
//! ```

pub mod budget;
pub mod event_driven;
pub mod policy;

pub use budget::{BatchBudget, CostBudget, CostOf, StepCost};
pub use event_driven::EventDrivenRollout;
pub use policy::{Candidate, LinearPolicy, PolicyBatch, PolicyOutput, PolicyQuery, PolicyScratch};

use crate::integrator::{Event, IntegrateError};
use crate::system::{HybridSystem, State};
use crate::trajectory::Trajectory;
use rayon::prelude::*;

/// Where and how one batch of rollouts starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolloutSpec<M, const NX: usize> {
    /// Time of knot 0 (s).
    pub t0: f64,
    /// Knot interval Δ (s).
    pub dt: f64,
    /// Substeps per knot (≥ 1): the policy is evaluated and the input held per substep of
    /// Δ / substeps. The input recorded for knot k is the one of its first substep.
    pub substeps: usize,
    /// Start state x₀.
    pub x0: State<NX>,
    /// Start mode (contact mask for a time-stepping simulator).
    pub mode0: M,
}

/// Sizes of one rollout, fixed when the buffers are allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RolloutShape {
    /// Knot intervals N (buffers hold N + 1 states).
    pub knots: usize,
    /// Substeps per knot.
    pub substeps: usize,
    /// Events reserved per step (more is allowed but allocates).
    pub max_events_per_step: usize,
    /// Contact-force entries per knot (0 for an engine without forces; 12 for four feet × 3).
    pub forces_per_knot: usize,
}

/// The output of one rollout, allocated once and overwritten in place.
#[derive(Clone, Debug)]
pub struct RolloutBuffer<M, const NX: usize, const NU: usize> {
    /// States, modes, inputs (first substep of each knot), events and cost.
    pub traj: Trajectory<M, NX, NU>,
    /// For each event of `traj.events[k][j]`, the substep of knot k in which it happened.
    pub event_substeps: Vec<Vec<usize>>,
    /// Contact-force entries per knot.
    pub forces_per_knot: usize,
    /// Mean contact forces over the substeps of each step, `forces_per_knot` per step.
    pub contact_forces: Vec<f64>,
    /// For each knot k, the knot of the followed trajectory whose input and gains the policy
    /// applied at its first substep (k itself unless an extension was followed, III-D). A
    /// planner publishes those gains with the knot: they are what the rollout really used.
    pub gain_knots: Vec<usize>,
}

impl<M: Copy, const NX: usize, const NU: usize> RolloutBuffer<M, NX, NU> {
    /// Allocates a buffer for `shape`.
    pub fn new(shape: &RolloutShape, t0: f64, dt: f64, mode: M) -> Self {
        let n = shape.knots;
        let mut traj = Trajectory::new(n, t0, dt, mode, shape.max_events_per_step);
        traj.reserve_trace(shape.substeps);
        Self {
            traj,
            event_substeps: (0..n).map(|_| Vec::with_capacity(shape.max_events_per_step)).collect(),
            forces_per_knot: shape.forces_per_knot,
            contact_forces: vec![0.0; n * shape.forces_per_knot],
            gain_knots: (0..n).collect(),
        }
    }
    /// Number of knot intervals N.
    pub fn horizon(&self) -> usize {
        self.traj.horizon()
    }
    /// Makes `self` a copy of `other`; allocates nothing between buffers of the same shape.
    pub fn copy_from(&mut self, other: &Self) {
        self.traj.copy_from(&other.traj);
        crate::trajectory::copy_nested(&mut self.event_substeps, &other.event_substeps);
        self.forces_per_knot = other.forces_per_knot;
        crate::trajectory::copy_vec(&mut self.contact_forces, &other.contact_forces);
        crate::trajectory::copy_vec(&mut self.gain_knots, &other.gain_knots);
    }
    /// Starts knot k: records its state, mode and the transitions before it, clears its events.
    pub fn begin_knot(&mut self, k: usize, x: &State<NX>, mode: M, transitions: usize) {
        self.traj.xs[k] = *x;
        self.traj.modes[k] = mode;
        self.traj.transitions_before[k] = transitions;
        self.traj.events[k].clear();
        self.event_substeps[k].clear();
    }
    /// Records the state at the start of substep j of knot k, the mode the policy was
    /// evaluated in and its input there (into `traj.trace`, when it was sized for substeps).
    pub fn record_substep(&mut self, k: usize, j: usize, x: &State<NX>, mode: M, u: &crate::system::Input<NU>) {
        let t = &mut self.traj.trace;
        let i = k * t.substeps + j;
        if t.substeps > 1 && i < t.xs.len() {
            t.xs[i] = *x;
            t.modes[i] = mode;
            t.us[i] = *u;
        }
    }
    /// Records an event inside step k at `substep`.
    pub fn push_event(&mut self, k: usize, substep: usize, event: Event<M, NX>) {
        self.traj.events[k].push(event);
        self.event_substeps[k].push(substep);
    }
    /// Records the final knot N.
    pub fn finish(&mut self, x: &State<NX>, mode: M, transitions: usize) {
        let n = self.horizon();
        self.traj.xs[n] = *x;
        self.traj.modes[n] = mode;
        self.traj.transitions_before[n] = transitions;
    }
    /// Mean contact forces of step k.
    pub fn contact_force(&self, k: usize) -> &[f64] {
        &self.contact_forces[k * self.forces_per_knot..(k + 1) * self.forces_per_knot]
    }
    /// Mutable mean contact forces of step k (written by the engine).
    pub fn contact_force_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.contact_forces[k * self.forces_per_knot..(k + 1) * self.forces_per_knot]
    }
}

/// Why one rollout of a batch failed (the line search then skips that candidate).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RolloutError {
    /// The event-driven integrator failed (Zeno, grazing, non-finite state).
    #[error(transparent)]
    Integrate(#[from] IntegrateError),
    /// The policy produced a non-finite input.
    #[error("non-finite input at knot {knot}")]
    NonFiniteInput {
        /// The knot.
        knot: usize,
    },
    /// The candidate's partial cost passed its budget after this step ([`budget`]): the line
    /// search would have rejected it, so the engine stopped.
    #[error("abandoned after step {knot}: over its cost budget")]
    OverBudget {
        /// The step.
        knot: usize,
    },
    /// An engine-specific failure (e.g. a simulator's contact solver).
    #[error("rollout failed at knot {knot}: {what}")]
    Engine {
        /// The knot.
        knot: usize,
        /// What failed.
        what: &'static str,
    },
}

/// Everything one rollout of a batch writes to: the output, the policy's scratch and the
/// engine's workspace. Allocated once per line-search candidate.
pub struct RolloutSlot<M, D, W, const NX: usize, const NU: usize> {
    /// The output.
    pub buffer: RolloutBuffer<M, NX, NU>,
    /// Scratch of the policy (system data, extension caches).
    pub policy_scratch: PolicyScratch<M, D, NX>,
    /// The engine's per-rollout workspace.
    pub workspace: W,
    /// Outcome of the last rollout into this slot.
    pub status: Result<(), RolloutError>,
}

impl<M: Copy, D, W, const NX: usize, const NU: usize> RolloutSlot<M, D, W, NX, NU> {
    /// A slot for `shape`.
    pub fn new(shape: &RolloutShape, policy_scratch: PolicyScratch<M, D, NX>, workspace: W, mode: M) -> Self {
        Self { buffer: RolloutBuffer::new(shape, 0.0, 1.0, mode), policy_scratch, workspace, status: Ok(()) }
    }
}

/// A system that rolls out closed-loop policies, one at a time or as a batch on a given pool.
///
/// `M` is the mode type (the solver's `HybridSystem::Mode`, e.g. a contact mask), `NX`, `NDX`,
/// `NU` the state, tangent and input dimensions.
pub trait BatchRollout<M, const NX: usize, const NDX: usize, const NU: usize>: Sync
where
    M: Copy + Eq + Send + Sync,
{
    /// Per-rollout scratch of the engine (a simulator's Data); `()` when none is needed.
    type Workspace: Send;

    /// Contact-force entries the engine reports per knot (0: none).
    fn forces_per_knot(&self) -> usize {
        0
    }

    /// Allocates one workspace for rollouts of `shape`.
    fn create_workspace(&self, shape: &RolloutShape) -> Self::Workspace;

    /// Rolls out `policy` from `spec` into `out` (whose length sets the number of knots).
    ///
    /// Call [`LinearPolicy::begin`] once first, then, at every substep j of knot k,
    /// `policy.input(scratch, &PolicyQuery { knot: k, substep: j, .. })` (or
    /// [`LinearPolicy::evaluate`]) with the current state, mode and number of events so far,
    /// hold that input over the substep, and record knots with [`RolloutBuffer::begin_knot`] /
    /// [`RolloutBuffer::finish`], the input of substep 0 in `out.traj.us[k]` and its gain knot
    /// in `out.gain_knots[k]`, every substep's state and input with
    /// [`RolloutBuffer::record_substep`], and events with [`RolloutBuffer::push_event`]. Must
    /// not allocate (the buffers are sized) and must be deterministic. When the policy has a
    /// [`LinearPolicy::budget`], an engine may charge each finished step to it
    /// ([`CostBudget::charge`]) and stop with its error once it is spent; one that never charges
    /// is still correct, only slower.
    fn rollout<S>(
        &self,
        spec: &RolloutSpec<M, NX>,
        policy: &LinearPolicy<'_, S, NX, NDX, NU>,
        scratch: &mut PolicyScratch<M, S::Data, NX>,
        workspace: &mut Self::Workspace,
        out: &mut RolloutBuffer<M, NX, NU>,
    ) -> Result<(), RolloutError>
    where
        S: HybridSystem<NX, NDX, NU, Mode = M> + Sync;

    /// Rolls out policy i of `batch` into `slots[i]` for every slot, on `pool` (or the calling
    /// thread), writing each slot's `status`. `slots.len()` must not exceed `batch.len()`.
    fn rollout_batch<S>(
        &self,
        pool: Option<&rayon::ThreadPool>,
        spec: &RolloutSpec<M, NX>,
        batch: &PolicyBatch<'_, S, NX, NDX, NU>,
        slots: &mut [RolloutSlot<M, S::Data, Self::Workspace, NX, NU>],
    ) where
        S: HybridSystem<NX, NDX, NU, Mode = M> + Sync,
    {
        let job = |(i, slot): (usize, &mut RolloutSlot<M, S::Data, Self::Workspace, NX, NU>)| {
            let policy = batch.policy(i);
            slot.status = self.rollout(spec, &policy, &mut slot.policy_scratch, &mut slot.workspace, &mut slot.buffer);
        };
        match pool {
            Some(pool) => pool.install(|| slots.par_iter_mut().enumerate().for_each(job)),
            None => slots.iter_mut().enumerate().for_each(job),
        }
    }
}
