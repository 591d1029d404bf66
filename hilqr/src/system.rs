//! The hybrid system abstraction (paper Def. 1) on a state manifold.
//!
//! A hybrid system is the tuple H = (J, Γ, D, F, G, R): a finite set of modes `J`
//! ([`HybridSystem::Mode`]), the transitions Γ ⊂ J×J ([`HybridSystem::transitions`]), per mode a
//! vector field F_I(t, x, u) ([`HybridSystem::flow`]), per transition a guard g_(I,J)(t, x, u)
//! whose zero crossing from positive to non-positive triggers the event
//! ([`HybridSystem::guard`]), and a reset R_(I,J)(t, x, u) ([`HybridSystem::reset`]).
//!
//! States live on a manifold of (embedding) dimension `NX` with tangent dimension `NDX`
//! (a quaternion-based floating base has NX = NDX + 1). Every Jacobian is taken in tangent
//! coordinates: a perturbation δx ∈ R^NDX of x means `integrate(x, δx)`. The domain D_I is
//! implicit: the set where every outgoing guard of I is positive.
//!
//! Sign conventions used by every method below:
//! * guards are **positive inside the domain**; an event fires when g ≤ 0 is reached;
//! * `flow` returns ẋ as a tangent vector (for a Euclidean state simply dx/dt);
//! * `difference(x0, x1)` is x1 ⊖ x0, so `integrate(x0, difference(x0, x1)) = x1`.

use nalgebra::{SMatrix, SVector};
use std::fmt::Debug;

/// A point of the state manifold (embedding coordinates).
pub type State<const NX: usize> = SVector<f64, NX>;
/// A tangent vector (perturbation or velocity) of the state manifold.
pub type Tangent<const NDX: usize> = SVector<f64, NDX>;
/// A control input.
pub type Input<const NU: usize> = SVector<f64, NU>;
/// A square matrix on the tangent space (state Jacobian, saltation matrix).
pub type TangentMatrix<const NDX: usize> = SMatrix<f64, NDX, NDX>;
/// An input-to-tangent Jacobian.
pub type InputMatrix<const NDX: usize, const NU: usize> = SMatrix<f64, NDX, NU>;

/// First-order expansion of a guard g_(I,J)(t, x, u).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardJacobian<const NDX: usize, const NU: usize> {
    /// D_x g as a column vector (the row vector transposed), tangent coordinates.
    pub dx: Tangent<NDX>,
    /// D_u g as a column vector.
    pub du: Input<NU>,
    /// D_t g (explicit time dependence, e.g. a moving surface).
    pub dt: f64,
}

impl<const NDX: usize, const NU: usize> GuardJacobian<NDX, NU> {
    /// A guard that depends only on the state: D_u g = 0, D_t g = 0.
    pub fn state_only(dx: Tangent<NDX>) -> Self {
        Self { dx, du: Input::zeros(), dt: 0.0 }
    }
}

/// First-order expansion of a reset R_(I,J)(t, x, u) in tangent coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResetJacobian<const NDX: usize, const NU: usize> {
    /// D_x R (post-event tangent ← pre-event tangent).
    pub dx: TangentMatrix<NDX>,
    /// D_u R (zero for every reset of the paper's examples).
    pub du: InputMatrix<NDX, NU>,
    /// D_t R (explicit time dependence).
    pub dt: Tangent<NDX>,
}

impl<const NDX: usize, const NU: usize> ResetJacobian<NDX, NU> {
    /// The reset depends on the state only, with Jacobian `dx`.
    pub fn state_only(dx: TangentMatrix<NDX>) -> Self {
        Self { dx, du: InputMatrix::zeros(), dt: Tangent::zeros() }
    }
    /// The identity reset.
    pub fn identity() -> Self {
        Self::state_only(TangentMatrix::identity())
    }
}

/// A hybrid dynamical system (Def. 1) with state manifold of embedding dimension `NX`, tangent
/// dimension `NDX` and `NU` inputs.
///
/// The model is immutable (`&self`); any scratch a system needs between calls lives in
/// [`HybridSystem::Data`], created once per worker by [`HybridSystem::create_data`] (Pinocchio's
/// Model/Data split). The solver and the integrator are generic over this trait, so the knot
/// loop has no dynamic dispatch.
pub trait HybridSystem<const NX: usize, const NDX: usize, const NU: usize> {
    /// A discrete mode: a small copyable id (enum).
    type Mode: Copy + Eq + Debug + Send + Sync + 'static;
    /// Per-worker scratch space (use `()` when none is needed).
    type Data: Send;

    /// Allocates the scratch space once.
    fn create_data(&self) -> Self::Data;

    /// x ⊕ δx: moves `x` along the tangent vector `dx`.
    fn integrate(&self, x: &State<NX>, dx: &Tangent<NDX>) -> State<NX>;

    /// x1 ⊖ x0: the tangent vector that carries `x0` to `x1`.
    fn difference(&self, x0: &State<NX>, x1: &State<NX>) -> Tangent<NDX>;

    /// Jacobians of `integrate(x, v)` with respect to `x` (in tangent coordinates) and `v`.
    /// The default (identity, identity) is exact for vector spaces and for abelian groups
    /// such as the circle; a Lie group such as SO(3) must override it.
    fn integrate_jacobians(
        &self,
        _x: &State<NX>,
        _v: &Tangent<NDX>,
        jx: &mut TangentMatrix<NDX>,
        jv: &mut TangentMatrix<NDX>,
    ) {
        jx.fill_with_identity();
        jv.fill_with_identity();
    }

    /// The modes that `from` can transition to (the outgoing edges of Γ).
    fn transitions(&self, from: Self::Mode) -> &[Self::Mode];

    /// The vector field F_I(t, x, u) of mode `mode`, as a tangent vector.
    fn flow(&self, data: &mut Self::Data, mode: Self::Mode, t: f64, x: &State<NX>, u: &Input<NU>)
        -> Tangent<NDX>;

    /// Jacobians D_x F_I (tangent coordinates) and D_u F_I, written into `fx` and `fu`.
    #[allow(clippy::too_many_arguments)]
    fn flow_jacobians(
        &self,
        data: &mut Self::Data,
        mode: Self::Mode,
        t: f64,
        x: &State<NX>,
        u: &Input<NU>,
        fx: &mut TangentMatrix<NDX>,
        fu: &mut InputMatrix<NDX, NU>,
    );

    /// The guard g_(from,to)(t, x, u): positive inside the domain of `from`.
    fn guard(&self, data: &mut Self::Data, from: Self::Mode, to: Self::Mode, t: f64, x: &State<NX>, u: &Input<NU>)
        -> f64;

    /// D_x g, D_u g and D_t g of the guard g_(from,to).
    #[allow(clippy::too_many_arguments)]
    fn guard_jacobian(
        &self,
        data: &mut Self::Data,
        from: Self::Mode,
        to: Self::Mode,
        t: f64,
        x: &State<NX>,
        u: &Input<NU>,
    ) -> GuardJacobian<NDX, NU>;

    /// The reset R_(from,to)(t, x⁻, u), giving x⁺.
    fn reset(&self, data: &mut Self::Data, from: Self::Mode, to: Self::Mode, t: f64, x: &State<NX>, u: &Input<NU>)
        -> State<NX>;

    /// D_x R, D_u R and D_t R of the reset R_(from,to), at the pre-event state.
    #[allow(clippy::too_many_arguments)]
    fn reset_jacobian(
        &self,
        data: &mut Self::Data,
        from: Self::Mode,
        to: Self::Mode,
        t: f64,
        x: &State<NX>,
        u: &Input<NU>,
    ) -> ResetJacobian<NDX, NU>;

    /// An analytic saltation matrix for (from, to) at (t, x⁻, u), if the system has one.
    /// `None` (the default) means: compute it generically from eq. 1. Consulted before any of
    /// the generic pieces is computed, so it is also the place for transitions that have no
    /// single guard (several contacts changing at once) and for the system's own fallbacks
    /// where eq. 1 is undefined (a grazing event). With an override the input term Ξ_u is zero.
    fn saltation_override(
        &self,
        _data: &mut Self::Data,
        _from: Self::Mode,
        _to: Self::Mode,
        _t: f64,
        _x_minus: &State<NX>,
        _u: &Input<NU>,
    ) -> Option<TangentMatrix<NDX>> {
        None
    }

    /// The exact flow of mode `mode` over `h` with `u` held, if the system has a closed form,
    /// with its Jacobians (tangent coordinates) written into `jac` when given. `None` (the
    /// default) means no closed form exists; the integrator then uses RK4.
    #[allow(clippy::too_many_arguments)]
    fn exact_flow(
        &self,
        _data: &mut Self::Data,
        _mode: Self::Mode,
        _t: f64,
        _x: &State<NX>,
        _u: &Input<NU>,
        _h: f64,
        _jac: Option<(&mut TangentMatrix<NDX>, &mut InputMatrix<NDX, NU>)>,
    ) -> Option<State<NX>> {
        None
    }
}
