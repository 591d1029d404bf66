//! Objectives: running cost J(x_k, u_k), terminal cost J_N(x_N) and optional transition costs
//! J_Nj(x(t̄_j⁻)) (eq. 25), with their first and second derivatives in tangent coordinates.

use crate::rollout::RolloutBuffer;
use crate::system::{Input, State, Tangent, TangentMatrix};
use nalgebra::SMatrix;

/// Second-order expansion of a running cost at (x, u).
#[derive(Clone, Copy, Debug)]
pub struct RunningExpansion<const NDX: usize, const NU: usize> {
    /// J_x.
    pub lx: Tangent<NDX>,
    /// J_u.
    pub lu: Input<NU>,
    /// J_xx.
    pub lxx: TangentMatrix<NDX>,
    /// J_ux.
    pub lux: SMatrix<f64, NU, NDX>,
    /// J_uu.
    pub luu: SMatrix<f64, NU, NU>,
}

impl<const NDX: usize, const NU: usize> Default for RunningExpansion<NDX, NU> {
    fn default() -> Self {
        Self { lx: Tangent::zeros(), lu: Input::zeros(), lxx: TangentMatrix::zeros(), lux: SMatrix::zeros(), luu: SMatrix::zeros() }
    }
}

/// Second-order expansion of a state-only cost (terminal or transition).
#[derive(Clone, Copy, Debug)]
pub struct StateExpansion<const NDX: usize> {
    /// Gradient.
    pub vx: Tangent<NDX>,
    /// Hessian.
    pub vxx: TangentMatrix<NDX>,
}

/// An objective for a horizon of N knots (Crocoddyl's running + terminal models).
///
/// `M` is the system's mode type, used only by the transition cost.
pub trait Cost<M, const NX: usize, const NDX: usize, const NU: usize> {
    /// J(x_k, u_k) at knot k.
    fn running(&self, k: usize, x: &State<NX>, u: &Input<NU>) -> f64;
    /// Expansion of J at knot k.
    fn running_expansion(&self, k: usize, x: &State<NX>, u: &Input<NU>, out: &mut RunningExpansion<NDX, NU>);
    /// J_N(x_N).
    fn terminal(&self, x: &State<NX>) -> f64;
    /// Expansion of J_N.
    fn terminal_expansion(&self, x: &State<NX>, out: &mut StateExpansion<NDX>);
    /// J(x_k, u_k) for a trajectory in `mode` after `transitions` events at knot k. The solver
    /// always calls this form; a cost whose reference depends on the hybrid mode (the hybrid
    /// cost update of IV-A, [`crate::mpc::TrackingCost`]) overrides it. Default: [`Cost::running`].
    fn running_in_mode(&self, k: usize, x: &State<NX>, u: &Input<NU>, _mode: M, _transitions: usize) -> f64 {
        self.running(k, x, u)
    }
    /// Mode-aware expansion (see [`Cost::running_in_mode`]). Default: [`Cost::running_expansion`].
    fn running_expansion_in_mode(
        &self,
        k: usize,
        x: &State<NX>,
        u: &Input<NU>,
        _mode: M,
        _transitions: usize,
        out: &mut RunningExpansion<NDX, NU>,
    ) {
        self.running_expansion(k, x, u, out)
    }
    /// J at knot k given the rollout's mean contact forces over step k (`forces`, the engine's
    /// `forces_per_knot` entries; empty when the engine reports none). The solver scores every
    /// rollout through this form, so a cost on contact forces sees the forces the engine
    /// really produced. Default: [`Cost::running_in_mode`].
    #[allow(clippy::too_many_arguments)]
    fn running_with_forces(&self, k: usize, x: &State<NX>, u: &Input<NU>, mode: M, transitions: usize, _forces: &[f64]) -> f64 {
        self.running_in_mode(k, x, u, mode, transitions)
    }
    /// Expansion of [`Cost::running_with_forces`] along the iterate, whose forces are given.
    /// Default: [`Cost::running_expansion_in_mode`].
    #[allow(clippy::too_many_arguments)]
    fn running_expansion_with_forces(
        &self,
        k: usize,
        x: &State<NX>,
        u: &Input<NU>,
        mode: M,
        transitions: usize,
        _forces: &[f64],
        out: &mut RunningExpansion<NDX, NU>,
    ) {
        self.running_expansion_in_mode(k, x, u, mode, transitions, out)
    }
    /// Mode-aware terminal cost. Default: [`Cost::terminal`].
    fn terminal_in_mode(&self, x: &State<NX>, _mode: M, _transitions: usize) -> f64 {
        self.terminal(x)
    }
    /// Mode-aware terminal expansion. Default: [`Cost::terminal_expansion`].
    fn terminal_expansion_in_mode(&self, x: &State<NX>, _mode: M, _transitions: usize, out: &mut StateExpansion<NDX>) {
        self.terminal_expansion(x, out)
    }
    /// Called with the rollout that has just become the solver's iterate — at the start of
    /// every solve and after every accepted step — before its cost is recomputed and it is
    /// linearised. A cost whose weights depend on the iterate (the input penalty scaled by the
    /// iterate's own contact forces, eq. 38-39) updates them here; the iterate and every
    /// candidate of the next line search are then scored with the same weights, so the
    /// acceptance test stays meaningful. Default: nothing.
    fn observe_iterate(&mut self, _iterate: &RolloutBuffer<M, NX, NU>) {}
    /// [`Cost::observe_iterate`] given the solver's thread pool (the solver calls this one), for
    /// a cost whose update is per-knot work worth spreading over the pool's threads; the result
    /// must not depend on the thread count. Default: `observe_iterate`.
    fn observe_iterate_on(&mut self, iterate: &RolloutBuffer<M, NX, NU>, _pool: Option<&rayon::ThreadPool>) {
        self.observe_iterate(iterate)
    }
    /// Whether any transition cost is present (lets the solver skip that work).
    fn has_transition_cost(&self) -> bool {
        false
    }
    /// Whether every running, transition and terminal value is ≥ 0 (sums of squares and hinge
    /// penalties with non-negative weights). Then a rollout's partial cost is a lower bound of
    /// its cost, and the line search may abandon a candidate once the partial cost exceeds what
    /// acceptance allows ([`crate::rollout::budget`]). Default: false (never abandoned).
    fn terms_are_nonnegative(&self) -> bool {
        false
    }
    /// J_Nj at the pre-event state of a transition `from → to` at time `t`.
    fn transition(&self, _from: M, _to: M, _t: f64, _x_minus: &State<NX>) -> f64 {
        0.0
    }
    /// Expansion of J_Nj (only called when [`Cost::has_transition_cost`]).
    fn transition_expansion(&self, _from: M, _to: M, _t: f64, _x_minus: &State<NX>, out: &mut StateExpansion<NDX>) {
        out.vx.fill(0.0);
        out.vxx.fill(0.0);
    }
}

/// A square matrix that is diagonal with entries ≥ 0, so that its quadratic form is never
/// negative: the check behind [`Cost::terms_are_nonnegative`] for quadratic costs (a general
/// PSD weight would also do, but is not recognised: false is always safe).
pub fn nonnegative_diagonal<const N: usize>(m: &SMatrix<f64, N, N>) -> bool {
    (0..N).all(|i| (0..N).all(|j| if i == j { m[(i, i)] >= 0.0 } else { m[(i, j)] == 0.0 }))
}

/// The paper's Sec. V objective on a vector-space state:
/// J = Σ_k u_kᵀ R u_k + (x_N − x_des)ᵀ Q_N (x_N − x_des) (no ½ factors), plus an optional
/// constant cost per transition of the listed kind (eq. 25 with J_Nj = constant).
#[derive(Clone, Copy, Debug)]
pub struct InputEffortCost<const N: usize, const NU: usize> {
    /// Per-knot input weight R.
    pub r: SMatrix<f64, NU, NU>,
    /// Terminal weight Q_N.
    pub q_terminal: SMatrix<f64, N, N>,
    /// Target x_des.
    pub x_des: SMatrix<f64, N, 1>,
    /// Constant cost added for every transition (0: none, as in all of Sec. V).
    pub per_transition: f64,
}

impl<M, const N: usize, const NU: usize> Cost<M, N, N, NU> for InputEffortCost<N, NU> {
    fn running(&self, _k: usize, _x: &State<N>, u: &Input<NU>) -> f64 {
        (u.transpose() * self.r * u)[0]
    }
    fn running_expansion(&self, _k: usize, _x: &State<N>, u: &Input<NU>, out: &mut RunningExpansion<N, NU>) {
        out.lx.fill(0.0);
        out.lxx.fill(0.0);
        out.lux.fill(0.0);
        out.lu = (self.r + self.r.transpose()) * u;
        out.luu = self.r + self.r.transpose();
    }
    fn terminal(&self, x: &State<N>) -> f64 {
        let d = x - self.x_des;
        (d.transpose() * self.q_terminal * d)[0]
    }
    fn terminal_expansion(&self, x: &State<N>, out: &mut StateExpansion<N>) {
        let d = x - self.x_des;
        let q2 = self.q_terminal + self.q_terminal.transpose();
        out.vx = q2 * d;
        out.vxx = q2;
    }
    fn has_transition_cost(&self) -> bool {
        self.per_transition != 0.0
    }
    fn terms_are_nonnegative(&self) -> bool {
        nonnegative_diagonal(&self.r) && nonnegative_diagonal(&self.q_terminal) && self.per_transition >= 0.0
    }
    fn transition(&self, _from: M, _to: M, _t: f64, _x: &State<N>) -> f64 {
        self.per_transition
    }
}


/// The Sec. V objective on a state manifold: J = Σ_k u_kᵀ R u_k + (x_N ⊖ x_des)ᵀ Q_N (x_N ⊖ x_des),
/// with the difference taken by the system. Derivatives treat ∂(x ⊖ x_des)/∂δx as the
/// identity, which is exact for vector spaces and abelian groups (the circle) and the usual
/// Gauss-Newton approximation on SO(3).
#[derive(Clone, Debug)]
pub struct TangentEffortCost<S, const NX: usize, const NDX: usize, const NU: usize> {
    /// The system, for `difference`.
    pub system: S,
    /// Per-knot input weight R.
    pub r: SMatrix<f64, NU, NU>,
    /// Terminal weight Q_N (tangent coordinates).
    pub q_terminal: SMatrix<f64, NDX, NDX>,
    /// Target x_des.
    pub x_des: State<NX>,
}

impl<S, const NX: usize, const NDX: usize, const NU: usize> Cost<S::Mode, NX, NDX, NU> for TangentEffortCost<S, NX, NDX, NU>
where
    S: crate::system::HybridSystem<NX, NDX, NU>,
{
    fn running(&self, _k: usize, _x: &State<NX>, u: &Input<NU>) -> f64 {
        (u.transpose() * self.r * u)[0]
    }
    fn running_expansion(&self, _k: usize, _x: &State<NX>, u: &Input<NU>, out: &mut RunningExpansion<NDX, NU>) {
        out.lx.fill(0.0);
        out.lxx.fill(0.0);
        out.lux.fill(0.0);
        out.lu = (self.r + self.r.transpose()) * u;
        out.luu = self.r + self.r.transpose();
    }
    fn terminal(&self, x: &State<NX>) -> f64 {
        let d = self.system.difference(&self.x_des, x);
        (d.transpose() * self.q_terminal * d)[0]
    }
    fn terminal_expansion(&self, x: &State<NX>, out: &mut StateExpansion<NDX>) {
        let d = self.system.difference(&self.x_des, x);
        let q2 = self.q_terminal + self.q_terminal.transpose();
        out.vx = q2 * d;
        out.vxx = q2;
    }
    fn terms_are_nonnegative(&self) -> bool {
        nonnegative_diagonal(&self.r) && nonnegative_diagonal(&self.q_terminal)
    }
}
