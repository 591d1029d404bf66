//! When a new state sample should cancel the solve in progress (IV-D).
//!
//! Samples arrive every 1-2 ms while a solve takes up to its 0.25 s budget, so a new sample on
//! its own is never a reason to restart: the next solve simply starts from the newest sample.
//! A solve is cancelled only when the world it plans for has changed — the measured mode
//! (contact mask) differs from the plan's at that time, or the measured state is far from the
//! plan's prediction — or on an operator command ([`crate::solver::CancelToken::cancel`] with
//! [`CancelReason::Operator`]).

use crate::solver::CancelReason;
use crate::system::{HybridSystem, State};

/// Thresholds for cancelling a solve on a new sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReplanTrigger {
    /// Cancel when ‖sample ⊖ predicted‖ (tangent norm) exceeds this.
    pub state_jump: f64,
    /// Cancel when the sample's mode differs from the predicted one.
    pub on_mode_change: bool,
}

impl Default for ReplanTrigger {
    /// 0.1 (tangent norm, e.g. m and m/s mixed) and mode changes on.
    fn default() -> Self {
        Self { state_jump: 0.1, on_mode_change: true }
    }
}

impl ReplanTrigger {
    /// Compares a sample with the plan's prediction for the same time.
    pub fn check<S, const NX: usize, const NDX: usize, const NU: usize>(
        &self,
        system: &S,
        predicted: (&State<NX>, S::Mode),
        sample: (&State<NX>, S::Mode),
    ) -> Option<CancelReason>
    where
        S: HybridSystem<NX, NDX, NU>,
    {
        if self.on_mode_change && predicted.1 != sample.1 {
            return Some(CancelReason::ContactChange);
        }
        if system.difference(predicted.0, sample.0).norm() > self.state_jump {
            return Some(CancelReason::StateJump);
        }
        None
    }
}
