//! The saltation matrix (paper Def. 2, eq. 1) computed generically from a system's pieces.
//!
//! Ξ = D_xR + (F_J − D_xR·F_I − D_tR)·D_xg / (D_tg + D_xg·F_I),
//!
//! with F_I = F_I(t, x⁻, u), F_J = F_J(t, x⁺, u), x⁺ = R(t, x⁻, u). When the guard depends on
//! the input (a lift-off guard on a contact force λ(x, u)) the event time moves with δu too,
//! which adds the input term Ξ_u = (F_J − D_xR·F_I − D_tR)·D_ug / ġ + D_uR, so that
//! δx⁺ = Ξ δx⁻ + Ξ_u δu to first order. The paper's backward pass (eq. 29-33) uses Ξ only;
//! the exact step linearisation uses both.

use crate::system::{HybridSystem, Input, InputMatrix, State, TangentMatrix};

/// Which matrix maps perturbations through a transition in the backward pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum TransitionLinearization {
    /// The saltation matrix Ξ (eq. 1): the paper's Ξ-iLQR.
    Saltation,
    /// The reset Jacobian D_xR only: Li & Wensing's variant, the paper's D_xR-iLQR.
    ResetJacobian,
}

/// The linearisation of one transition.
#[derive(Clone, Copy, Debug)]
pub struct TransitionJacobian<const NDX: usize, const NU: usize> {
    /// δx⁺ ← δx⁻ (Ξ or D_xR).
    pub x: TangentMatrix<NDX>,
    /// δx⁺ ← δu (Ξ_u; zero for D_xR apart from D_uR).
    pub u: InputMatrix<NDX, NU>,
    /// The guard's time derivative ġ = D_tg + D_xg·F_I (+ nothing for u held); negative for a
    /// transversal crossing; NaN when a system's override supplied Ξ.
    pub guard_rate: f64,
}

/// The saltation matrix Ξ and its input term Ξ_u at the event (t, x⁻, u), eq. 1.
///
/// An analytic [`HybridSystem::saltation_override`] is consulted **first**: when it answers,
/// its Ξ is used and none of the generic pieces (reset, both flows, guard and reset Jacobians)
/// is computed — an event that changes several contacts at once has no single guard, and on a
/// rigid-body model those pieces cost more than the analytic Ξ. Ξ_u is then zero (the paper's
/// backward pass, eq. 28, has no input term) and `guard_rate` is NaN.
#[allow(clippy::too_many_arguments)]
pub fn saltation<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    from: S::Mode,
    to: S::Mode,
    t: f64,
    x_minus: &State<NX>,
    u: &Input<NU>,
) -> TransitionJacobian<NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    if let Some(xi) = sys.saltation_override(data, from, to, t, x_minus, u) {
        return TransitionJacobian { x: xi, u: InputMatrix::zeros(), guard_rate: f64::NAN };
    }
    let x_plus = sys.reset(data, from, to, t, x_minus, u);
    let f_i = sys.flow(data, from, t, x_minus, u);
    let f_j = sys.flow(data, to, t, &x_plus, u);
    let dg = sys.guard_jacobian(data, from, to, t, x_minus, u);
    let dr = sys.reset_jacobian(data, from, to, t, x_minus, u);
    let guard_rate = dg.dt + dg.dx.dot(&f_i);
    // (F_J − D_xR·F_I − D_tR): the jump of the vector field seen through the reset.
    let jump = f_j - dr.dx * f_i - dr.dt;
    let x = dr.dx + jump * dg.dx.transpose() / guard_rate;
    let u_term = dr.du + jump * dg.du.transpose() / guard_rate;
    TransitionJacobian { x, u: u_term, guard_rate }
}

/// The reset-Jacobian linearisation of Li & Wensing [24]: δx⁺ = D_xR δx⁻ (+ D_uR δu).
#[allow(clippy::too_many_arguments)]
pub fn reset_jacobian_map<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    from: S::Mode,
    to: S::Mode,
    t: f64,
    x_minus: &State<NX>,
    u: &Input<NU>,
) -> TransitionJacobian<NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    let dr = sys.reset_jacobian(data, from, to, t, x_minus, u);
    let f_i = sys.flow(data, from, t, x_minus, u);
    let dg = sys.guard_jacobian(data, from, to, t, x_minus, u);
    TransitionJacobian { x: dr.dx, u: dr.du, guard_rate: dg.dt + dg.dx.dot(&f_i) }
}

/// Dispatches on the chosen [`TransitionLinearization`].
#[allow(clippy::too_many_arguments)]
pub fn transition_jacobian<S, const NX: usize, const NDX: usize, const NU: usize>(
    kind: TransitionLinearization,
    sys: &S,
    data: &mut S::Data,
    from: S::Mode,
    to: S::Mode,
    t: f64,
    x_minus: &State<NX>,
    u: &Input<NU>,
) -> TransitionJacobian<NDX, NU>
where
    S: HybridSystem<NX, NDX, NU>,
{
    match kind {
        TransitionLinearization::Saltation => saltation(sys, data, from, to, t, x_minus, u),
        TransitionLinearization::ResetJacobian => reset_jacobian_map(sys, data, from, to, t, x_minus, u),
    }
}
