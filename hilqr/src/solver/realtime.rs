//! Real-time controls of a solve (IV-D): explicit cancellation, and a hook that receives
//! every improved iterate (the sub-optimal trajectory after each accepted forward pass) so
//! that a tracker can use it before the solve ends. The wall-clock budget itself is
//! [`crate::SolverSettings::time_budget`].
//!
//! A solve is cancelled only by its budget or by an explicit [`CancelToken::cancel`] — a
//! contact-mask change, a large state jump, an operator command (see
//! [`crate::mpc::ReplanTrigger`]) — never merely because a new state sample arrived: samples
//! come every 1-2 ms, far faster than a solve.

use crate::rollout::{Candidate, RolloutBuffer};
use crate::solver::backward::Gains;
use crate::trajectory::Trajectory;
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Why a solve was cancelled from outside.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CancelReason {
    /// The measured contact mask differs from the one the solve started from.
    ContactChange,
    /// The measured state jumped far from the one the solve started from.
    StateJump,
    /// An operator (or supervisor) command.
    Operator,
}

impl CancelReason {
    fn code(self) -> u8 {
        match self {
            Self::ContactChange => 1,
            Self::StateJump => 2,
            Self::Operator => 3,
        }
    }
    fn from_code(c: u8) -> Option<Self> {
        match c {
            1 => Some(Self::ContactChange),
            2 => Some(Self::StateJump),
            3 => Some(Self::Operator),
            _ => None,
        }
    }
}

/// A cloneable, thread-safe cancellation flag shared between a solver and its owner. The
/// solver checks it before every iteration and between line-search tries, and clears it when
/// a new solve starts.
#[derive(Clone, Debug, Default)]
pub struct CancelToken(Arc<AtomicU8>);

impl CancelToken {
    /// A token that is not cancelled.
    pub fn new() -> Self {
        Self::default()
    }
    /// Requests cancellation of the solve in progress (the first reason wins).
    pub fn cancel(&self, reason: CancelReason) {
        let _ = self.0.compare_exchange(0, reason.code(), Ordering::AcqRel, Ordering::Acquire);
    }
    /// The pending request, if any.
    pub fn reason(&self) -> Option<CancelReason> {
        CancelReason::from_code(self.0.load(Ordering::Acquire))
    }
    /// True when a cancellation is pending.
    pub fn is_cancelled(&self) -> bool {
        self.reason().is_some()
    }
    /// Clears a pending request (done by the solver when a solve starts).
    pub fn clear(&self) {
        self.0.store(0, Ordering::Release);
    }
}

/// An improved iterate, handed to the callback right after it was accepted.
pub struct ImprovedIterate<'a, M, const NX: usize, const NDX: usize, const NU: usize> {
    /// Iteration number (1-based).
    pub iteration: usize,
    /// Its cost J.
    pub cost: f64,
    /// Unregularised |δJ| of the backward pass that produced it.
    pub dj: f64,
    /// The winning candidate.
    pub candidate: Candidate,
    /// Wall time since the solve started.
    pub elapsed: Duration,
    /// The iterate (states, inputs, modes, events).
    pub trajectory: &'a Trajectory<M, NX, NU>,
    /// The feedback gains of the backward pass that produced it (K_k for tracking it).
    pub gains: &'a Gains<NDX, NU>,
    /// The iterate as the rollout engine returned it: per knot the mean contact forces and the
    /// knot whose gains its policy applied (`gains.K[rollout.gain_knots[k]]` is what the
    /// rollout used at knot k; it differs from K_k where an extension was followed, III-D).
    pub rollout: &'a RolloutBuffer<M, NX, NU>,
}

/// The per-iterate hook: called on the solver's thread, so it should be quick (copy into a
/// preallocated buffer or a message, then return).
pub type IterateCallback<M, const NX: usize, const NDX: usize, const NU: usize> = Box<dyn for<'a> FnMut(&ImprovedIterate<'a, M, NX, NDX, NU>) + Send>;

/// An owned copy of an improved iterate, for [`channel_callback`].
#[derive(Clone, Debug)]
pub struct IterateMessage<M, const NX: usize, const NDX: usize, const NU: usize> {
    /// Iteration number.
    pub iteration: usize,
    /// Cost J.
    pub cost: f64,
    /// |δJ|.
    pub dj: f64,
    /// Wall time since the solve started.
    pub elapsed: Duration,
    /// The iterate.
    pub trajectory: Trajectory<M, NX, NU>,
    /// Its gains.
    pub gains: Gains<NDX, NU>,
}

/// A callback that sends a copy of every improved iterate down a channel. Convenient, but it
/// allocates a copy per iterate; a real-time planner writes into shared memory instead.
pub fn channel_callback<M, const NX: usize, const NDX: usize, const NU: usize>(
    sender: std::sync::mpsc::Sender<IterateMessage<M, NX, NDX, NU>>,
) -> IterateCallback<M, NX, NDX, NU>
where
    M: Clone + Send + 'static,
{
    Box::new(move |it: &ImprovedIterate<'_, M, NX, NDX, NU>| {
        let _ = sender.send(IterateMessage {
            iteration: it.iteration,
            cost: it.cost,
            dj: it.dj,
            elapsed: it.elapsed,
            trajectory: it.trajectory.clone(),
            gains: it.gains.clone(),
        });
    })
}
