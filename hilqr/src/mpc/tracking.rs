//! The tracking cost of HiLQR MPC (eq. 34-35 with the erratum (u − û)ᵀR(u − û)):
//!
//! J = Σ_{k<N} (x_k ⊖ x̂_{i+k})ᵀ Q_{i+k} (x_k ⊖ x̂_{i+k}) + (u_k − û_{i+k})ᵀ R_{i+k} (u_k − û_{i+k})
//!   + (x_N ⊖ x̂_{i+N})ᵀ Q_N (x_N ⊖ x̂_{i+N}),
//!
//! where i is the horizon's offset into the target, Q and R may vary along the target, and
//! x ⊖ x̂ is the system's manifold difference (derivatives take ∂(x ⊖ x̂)/∂δx ≈ I, exact on
//! vector spaces and the circle, Gauss-Newton on SO(3)). With the hybrid cost update (IV-A,
//! switchable) the mode-aware forms compare a knot whose mode differs from the target's with
//! the target's extension of the same mode ([`HybridReference::target`]), for the cost and for
//! its derivatives alike.

use super::reference::HybridReference;
use crate::cost::{nonnegative_diagonal, Cost, RunningExpansion, StateExpansion};
use crate::system::{HybridSystem, Input, State, TangentMatrix};
use nalgebra::SMatrix;
use std::sync::Arc;

/// Q_i, R_i and the terminal Q_N along the target (one entry per target knot, or fewer: the
/// last entry repeats).
///
/// With the hybrid update a knot compared with an extension uses the weights of the knot the
/// extension is anchored at, i.e. of the segment of its own mode. Weights that differ between
/// segments then move with the mode: e.g. for an impact that scales velocity errors by e,
/// post-impact weights Q/e² make the cost of a timing error the same on both sides of the
/// reset, so that the discrete cost has no kink when the impact crosses a knot.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingWeights<const NDX: usize, const NU: usize> {
    /// Q_i (tangent coordinates).
    pub q: Vec<TangentMatrix<NDX>>,
    /// R_i.
    pub r: Vec<SMatrix<f64, NU, NU>>,
    /// Q_N used when the horizon ends at target knot i.
    pub q_terminal: Vec<TangentMatrix<NDX>>,
}

impl<const NDX: usize, const NU: usize> TrackingWeights<NDX, NU> {
    /// Constant Q, R and Q_N.
    pub fn constant(q: TangentMatrix<NDX>, r: SMatrix<f64, NU, NU>, q_terminal: TangentMatrix<NDX>) -> Self {
        Self { q: vec![q], r: vec![r], q_terminal: vec![q_terminal] }
    }
    /// Q_i.
    pub fn q_at(&self, i: usize) -> &TangentMatrix<NDX> {
        &self.q[i.min(self.q.len() - 1)]
    }
    /// R_i.
    pub fn r_at(&self, i: usize) -> &SMatrix<f64, NU, NU> {
        &self.r[i.min(self.r.len() - 1)]
    }
    /// Q_N at target knot i.
    pub fn q_terminal_at(&self, i: usize) -> &TangentMatrix<NDX> {
        &self.q_terminal[i.min(self.q_terminal.len() - 1)]
    }
}

/// The tracking objective of one horizon (see the module docs).
#[derive(Clone, Debug)]
pub struct TrackingCost<S, const NX: usize, const NDX: usize, const NU: usize>
where
    S: HybridSystem<NX, NDX, NU>,
{
    /// The system, for `difference`.
    pub system: S,
    /// The target with its extensions.
    pub reference: Arc<HybridReference<S::Mode, NX, NU>>,
    /// Weights.
    pub weights: TrackingWeights<NDX, NU>,
    /// Target knot of the horizon's knot 0.
    pub offset: usize,
    /// Horizon N (the terminal cost compares x_N with target knot offset + N).
    pub horizon: usize,
    /// The event-driven hybrid cost update (IV-A) on or off.
    pub hybrid_update: bool,
    /// Longest time (s) past (before) a target transition for which its extension is used.
    pub max_extension: f64,
    /// Per horizon knot k, an input weight that replaces R_i (empty: R_i from `weights`). Set
    /// by a cost that scales R with the iterate's contact forces (eq. 38-39) in its
    /// `observe_iterate`; the last entry repeats.
    pub input_weights: Vec<SMatrix<f64, NU, NU>>,
}

impl<S, const NX: usize, const NDX: usize, const NU: usize> TrackingCost<S, NX, NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    fn target(&self, i: usize, mode: Option<S::Mode>) -> (State<NX>, Input<NU>, usize) {
        match mode {
            Some(m) => self.reference.target(i, m, self.hybrid_update, self.max_extension),
            None => (self.reference.state(i), self.reference.input(i), i),
        }
    }
    /// R for target knot w at horizon knot i − offset.
    fn r_at(&self, i: usize, w: usize) -> &SMatrix<f64, NU, NU> {
        match self.input_weights.len() {
            0 => self.weights.r_at(w),
            n => &self.input_weights[(i.saturating_sub(self.offset)).min(n - 1)],
        }
    }
    fn running_at(&self, i: usize, x: &State<NX>, u: &Input<NU>, mode: Option<S::Mode>) -> f64 {
        let (xr, ur, w) = self.target(i, mode);
        let d = self.system.difference(&xr, x);
        let du = u - ur;
        (d.transpose() * self.weights.q_at(w) * d)[0] + (du.transpose() * self.r_at(i, w) * du)[0]
    }
    fn running_expansion_at(&self, i: usize, x: &State<NX>, u: &Input<NU>, mode: Option<S::Mode>, out: &mut RunningExpansion<NDX, NU>) {
        let (xr, ur, w) = self.target(i, mode);
        let q = self.weights.q_at(w);
        let r = self.r_at(i, w);
        let q2 = q + q.transpose();
        let r2 = r + r.transpose();
        out.lx = q2 * self.system.difference(&xr, x);
        out.lxx = q2;
        out.lu = r2 * (u - ur);
        out.luu = r2;
        out.lux.fill(0.0);
    }
    fn terminal_at(&self, x: &State<NX>, mode: Option<S::Mode>) -> f64 {
        let i = self.offset + self.horizon;
        let (xr, _, w) = self.target(i, mode);
        let d = self.system.difference(&xr, x);
        (d.transpose() * self.weights.q_terminal_at(w) * d)[0]
    }
    fn terminal_expansion_at(&self, x: &State<NX>, mode: Option<S::Mode>, out: &mut StateExpansion<NDX>) {
        let i = self.offset + self.horizon;
        let (xr, _, w) = self.target(i, mode);
        let qn = self.weights.q_terminal_at(w);
        let q2 = qn + qn.transpose();
        out.vx = q2 * self.system.difference(&xr, x);
        out.vxx = q2;
    }
}

impl<S, const NX: usize, const NDX: usize, const NU: usize> Cost<S::Mode, NX, NDX, NU> for TrackingCost<S, NX, NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    fn running(&self, k: usize, x: &State<NX>, u: &Input<NU>) -> f64 {
        self.running_at(self.offset + k, x, u, None)
    }
    fn running_expansion(&self, k: usize, x: &State<NX>, u: &Input<NU>, out: &mut RunningExpansion<NDX, NU>) {
        self.running_expansion_at(self.offset + k, x, u, None, out)
    }
    fn terminal(&self, x: &State<NX>) -> f64 {
        self.terminal_at(x, None)
    }
    fn terminal_expansion(&self, x: &State<NX>, out: &mut StateExpansion<NDX>) {
        self.terminal_expansion_at(x, None, out)
    }
    fn running_in_mode(&self, k: usize, x: &State<NX>, u: &Input<NU>, mode: S::Mode, _transitions: usize) -> f64 {
        self.running_at(self.offset + k, x, u, Some(mode))
    }
    fn running_expansion_in_mode(&self, k: usize, x: &State<NX>, u: &Input<NU>, mode: S::Mode, _transitions: usize, out: &mut RunningExpansion<NDX, NU>) {
        self.running_expansion_at(self.offset + k, x, u, Some(mode), out)
    }
    fn terminal_in_mode(&self, x: &State<NX>, mode: S::Mode, _transitions: usize) -> f64 {
        self.terminal_at(x, Some(mode))
    }
    fn terminal_expansion_in_mode(&self, x: &State<NX>, mode: S::Mode, _transitions: usize, out: &mut StateExpansion<NDX>) {
        self.terminal_expansion_at(x, Some(mode), out)
    }
    /// True when every Q, R and Q_N is diagonal with non-negative entries (a general PSD
    /// weight would also do, but is not checked: false is always safe).
    fn terms_are_nonnegative(&self) -> bool {
        let w = &self.weights;
        w.q.iter().chain(&w.q_terminal).all(nonnegative_diagonal) && w.r.iter().chain(&self.input_weights).all(nonnegative_diagonal)
    }
}
