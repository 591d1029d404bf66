//! Scratch memory and results of the derivative half of the crate (issue 6), kept apart from the
//! forward algorithms' workspaces in [`crate::data`].
//!
//! Key (all derivative algorithms): quantities marked "world" are spatial vectors expressed in the
//! world frame at the world origin (Pinocchio's `ov`, `oa_gf`, `oYcrb`, `J`); per-dof vectors are
//! indexed by velocity index (0..6 the base, then the joints), per-body vectors by body.
//! Every Jacobian is taken in the tangent space: a perturbation δq ∈ ℝⁿᵛ of q means
//! `integrate(q, δq)` (base perturbed on the right, in the base frame, as in Pinocchio).
//! Hybrid-system matrices act on δx = (δq, δv) ∈ ℝ²ⁿᵛ.

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Inertia, Motion};
use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

/// RNEA / ABA derivative scratch and results ([`crate::rnea_derivatives`],
/// [`crate::aba_derivatives`]).
#[derive(Clone, Debug)]
pub struct DerivativeWorkspace<T: Scalar> {
    /// Body twist, world.
    pub velocity: Vec<Motion<T>>,
    /// Body acceleration with gravity folded in (`a − g`), world.
    pub acceleration_gf: Vec<Motion<T>>,
    /// Composite (subtree) rigid inertia, world, 6×6 in (linear, angular) order.
    pub composite_inertia: Vec<Matrix6<T>>,
    /// Composite `İ + [h ×*]`-type operator (Pinocchio's `doYcrb` plus the momentum cross
    /// matrix): `Σ (v×* I − I v× + H(I v))` over the subtree, world.
    pub composite_rate: Vec<Matrix6<T>>,
    /// Composite wrench transmitted by each body's joint (Σ over the subtree of `I a + v ×* I v`), world.
    pub force: Vec<Force<T>>,
    /// Motion subspace column of each dof, world (the columns of the spatial Jacobian).
    pub motion_subspace: Vec<Vector6<T>>,
    /// Twist of the parent body of each dof's body, world (zero for the base dofs).
    pub parent_velocity: Vec<Motion<T>>,
    /// Acceleration (gravity folded) of the parent body of each dof's body, world (`−g` for the base dofs).
    pub parent_acceleration_gf: Vec<Motion<T>>,
    pub(crate) alpha: Vec<Vector6<T>>,
    pub(crate) beta: Vec<Vector6<T>>,
    pub(crate) gamma: Vec<Vector6<T>>,
    pub(crate) p: Vec<Vector6<T>>,
    pub(crate) q: Vec<Vector6<T>>,
    pub(crate) g: Vec<Vector6<T>>,
    pub(crate) hv: Vec<Vector6<T>>,
    /// Per body: world-frame inertia and velocity-product wrench `v ×* I v` (the
    /// acceleration-independent part of the body wrench, kept between the two RNEA-derivative
    /// passes).
    pub(crate) body_inertia_world: Vec<Inertia<T>>,
    pub(crate) velocity_wrench: Vec<Force<T>>,
    /// Result of [`crate::rnea_derivatives`]: τ = RNEA(q, v, a), len nv.
    pub tau: DVector<T>,
    /// Result of [`crate::rnea_derivatives`]: ∂τ/∂q (tangent space), nv × nv.
    pub dtau_dq: DMatrix<T>,
    /// Result of [`crate::rnea_derivatives`]: ∂τ/∂v, nv × nv.
    pub dtau_dv: DMatrix<T>,
    /// Result of [`crate::rnea_derivatives`]: ∂τ/∂a = M (both triangles, armature included).
    pub dtau_da: DMatrix<T>,
    /// Result of [`crate::aba_derivatives`]: q̈, len nv.
    pub ddq: DVector<T>,
    /// Result of [`crate::aba_derivatives`]: ∂q̈/∂q (tangent space), nv × nv.
    pub ddq_dq: DMatrix<T>,
    /// Result of [`crate::aba_derivatives`]: ∂q̈/∂v, nv × nv.
    pub ddq_dv: DMatrix<T>,
    /// Result of [`crate::aba_derivatives`] and [`crate::stance_dynamics_derivatives`]:
    /// M⁻¹ = ∂q̈/∂τ of the unconstrained dynamics (both triangles), nv × nv.
    pub minv: DMatrix<T>,
}

/// Stance-dynamics and impact-map derivative scratch and results
/// ([`crate::stance_dynamics_derivatives`], [`crate::impact_map_derivatives`]).
#[derive(Clone, Debug)]
pub struct ContactDerivativeWorkspace<T: Scalar> {
    /// ∂q̈/∂q of the stance dynamics, nv × nv.
    pub ddq_dq: DMatrix<T>,
    /// ∂q̈/∂v of the stance dynamics, nv × nv.
    pub ddq_dv: DMatrix<T>,
    /// ∂q̈/∂τ of the stance dynamics (`M⁻¹ − M⁻¹Jᵀ G⁻¹ J M⁻¹`), nv × nv.
    pub ddq_dtau: DMatrix<T>,
    /// ∂λ/∂q: rows `3i..3i+3` for foot i (world frame, zero rows for swing feet), 3·nfeet × nv.
    pub force_dq: DMatrix<T>,
    /// ∂λ/∂v, 3·nfeet × nv.
    pub force_dv: DMatrix<T>,
    /// ∂λ/∂τ, 3·nfeet × nv.
    pub force_dtau: DMatrix<T>,
    /// Result of [`crate::impact_map_derivatives`]: ∂v⁺/∂q (analytical), nv × nv.
    pub v_plus_dq: DMatrix<T>,
    /// Result of [`crate::impact_map_derivatives`]: ∂v⁺/∂v⁻ = I − M⁻¹Jᵀ G⁻¹ J, nv × nv.
    pub v_plus_dv: DMatrix<T>,
    /// Result of [`crate::impact_map_derivatives`]: ∂Λ/∂q (rows per foot as `force_dq`).
    pub impulse_dq: DMatrix<T>,
    /// Result of [`crate::impact_map_derivatives`]: ∂Λ/∂v⁻.
    pub impulse_dv: DMatrix<T>,
    /// ∂(inverse dynamics with the contact forces held)/∂q or the impulse analogue, nv × nv.
    pub(crate) id_q: DMatrix<T>,
    pub(crate) id_v: DMatrix<T>,
    /// Constraint partials (active rows on top), 3·nfeet × nv.
    pub(crate) c_q: DMatrix<T>,
    pub(crate) c_v: DMatrix<T>,
    /// `M⁻¹ (·)` products, nv × nv.
    pub(crate) y_q: DMatrix<T>,
    pub(crate) y_v: DMatrix<T>,
    /// `W = M⁻¹ Jᵀ`, nv × 3·nfeet.
    pub(crate) w: DMatrix<T>,
    /// Packed λ-rate blocks (active rows on top), 3·nfeet × nv.
    pub(crate) dl_q: DMatrix<T>,
    pub(crate) dl_v: DMatrix<T>,
    pub(crate) dl_tau: DMatrix<T>,
    /// Packed forces / impulses of the active rows, len 3·nfeet.
    pub(crate) lambda: DVector<T>,
    /// Scratch, len nv.
    pub(crate) tmp: DVector<T>,
}

/// Hybrid-system pieces for the A1 planner: flow Jacobians, saltation matrices and step
/// linearisations ([`crate::hybrid`]). All matrices act on δx = (δq, δv) (2nv) and δτ (nv).
/// (`Default` is the empty workspace, used only to move it out of `Data` during a call.)
#[derive(Clone, Debug)]
pub struct HybridWorkspace<T: Scalar> {
    /// Result of [`crate::hybrid::flow_jacobians`]: D_x F, 2nv × 2nv.
    pub flow_dx: DMatrix<T>,
    /// Result of [`crate::hybrid::flow_jacobians`]: D_τ F, 2nv × nv.
    pub flow_dtau: DMatrix<T>,
    /// Result of the saltation calls: Ξ, 2nv × 2nv.
    pub saltation: DMatrix<T>,
    /// Result of the saltation calls: Ξ_τ (input term; zero at touchdown), 2nv × nv.
    pub saltation_dtau: DMatrix<T>,
    /// Result of [`crate::hybrid::touchdown_saltation`]: D_x R, 2nv × 2nv.
    pub reset_dx: DMatrix<T>,
    /// Guard Jacobian D_x g of the last saltation call, len 2nv.
    pub guard_dx: DVector<T>,
    /// Guard Jacobian D_τ g of the last saltation call (zero at touchdown), len nv.
    pub guard_dtau: DVector<T>,
    /// Pre-event state derivative f⁻ = (v⁻, q̈⁻), len 2nv.
    pub f_minus: DVector<T>,
    /// Post-event state derivative f⁺ = (v⁺, q̈⁺), len 2nv.
    pub f_plus: DVector<T>,
    /// Post-event velocity of the last saltation call, len nv.
    pub v_plus: DVector<T>,
    /// Result of [`crate::hybrid::step_derivatives`] / [`crate::hybrid::event_step_derivatives`]:
    /// A = ∂x_{k+1}/∂x_k, 2nv × 2nv.
    pub step_a: DMatrix<T>,
    /// Result of the step calls: B = ∂x_{k+1}/∂τ_k, 2nv × nv.
    pub step_b: DMatrix<T>,
    /// Result of [`crate::hybrid::step`] / [`crate::hybrid::event_step_derivatives`]: q_{k+1}, len nq.
    pub q_next: DVector<T>,
    /// Result of the step calls: v_{k+1}, len nv.
    pub v_next: DVector<T>,
    pub(crate) a_pre: DMatrix<T>,
    pub(crate) b_pre: DMatrix<T>,
    pub(crate) m6: DMatrix<T>,
    pub(crate) m6b: DMatrix<T>,
    pub(crate) mu: DMatrix<T>,
    pub(crate) mu2: DMatrix<T>,
    pub(crate) jq: DMatrix<T>,
    pub(crate) jv: DMatrix<T>,
    pub(crate) q_mid: DVector<T>,
    pub(crate) v_mid: DVector<T>,
    pub(crate) w: DVector<T>,
    pub(crate) x2: DVector<T>,
}

impl<T: Scalar> DerivativeWorkspace<T> {
    pub(crate) fn new(model: &Model<T>) -> Self {
        let (nb, nv) = (model.nbodies(), model.nv);
        let z6 = || vec![Vector6::zeros(); nv];
        Self {
            velocity: vec![Motion::zero(); nb],
            acceleration_gf: vec![Motion::zero(); nb],
            composite_inertia: vec![Matrix6::zeros(); nb],
            composite_rate: vec![Matrix6::zeros(); nb],
            force: vec![Force::zero(); nb],
            motion_subspace: z6(),
            parent_velocity: vec![Motion::zero(); nv],
            parent_acceleration_gf: vec![Motion::zero(); nv],
            alpha: z6(),
            beta: z6(),
            gamma: z6(),
            p: z6(),
            q: z6(),
            g: z6(),
            hv: z6(),
            body_inertia_world: vec![Inertia::zero(); nb],
            velocity_wrench: vec![Force::zero(); nb],
            tau: DVector::zeros(nv),
            dtau_dq: DMatrix::zeros(nv, nv),
            dtau_dv: DMatrix::zeros(nv, nv),
            dtau_da: DMatrix::zeros(nv, nv),
            ddq: DVector::zeros(nv),
            ddq_dq: DMatrix::zeros(nv, nv),
            ddq_dv: DMatrix::zeros(nv, nv),
            minv: DMatrix::zeros(nv, nv),
        }
    }
}

impl<T: Scalar> ContactDerivativeWorkspace<T> {
    pub(crate) fn new(model: &Model<T>) -> Self {
        let (nv, nc) = (model.nv, 3 * model.nfeet());
        let sq = || DMatrix::zeros(nv, nv);
        let fc = || DMatrix::zeros(nc, nv);
        Self {
            ddq_dq: sq(),
            ddq_dv: sq(),
            ddq_dtau: sq(),
            force_dq: fc(),
            force_dv: fc(),
            force_dtau: fc(),
            v_plus_dq: sq(),
            v_plus_dv: sq(),
            impulse_dq: fc(),
            impulse_dv: fc(),
            id_q: sq(),
            id_v: sq(),
            c_q: fc(),
            c_v: fc(),
            y_q: sq(),
            y_v: sq(),
            w: DMatrix::zeros(nv, nc),
            dl_q: fc(),
            dl_v: fc(),
            dl_tau: fc(),
            lambda: DVector::zeros(nc),
            tmp: DVector::zeros(nv),
        }
    }
}

impl<T: Scalar> HybridWorkspace<T> {
    pub(crate) fn new(model: &Model<T>) -> Self {
        let (nv, nx) = (model.nv, 2 * model.nv);
        Self {
            flow_dx: DMatrix::zeros(nx, nx),
            flow_dtau: DMatrix::zeros(nx, nv),
            saltation: DMatrix::zeros(nx, nx),
            saltation_dtau: DMatrix::zeros(nx, nv),
            reset_dx: DMatrix::zeros(nx, nx),
            guard_dx: DVector::zeros(nx),
            guard_dtau: DVector::zeros(nv),
            f_minus: DVector::zeros(nx),
            f_plus: DVector::zeros(nx),
            v_plus: DVector::zeros(nv),
            step_a: DMatrix::zeros(nx, nx),
            step_b: DMatrix::zeros(nx, nv),
            q_next: DVector::zeros(model.nq),
            v_next: DVector::zeros(nv),
            a_pre: DMatrix::zeros(nx, nx),
            b_pre: DMatrix::zeros(nx, nv),
            m6: DMatrix::zeros(nx, nx),
            m6b: DMatrix::zeros(nx, nx),
            mu: DMatrix::zeros(nx, nv),
            mu2: DMatrix::zeros(nx, nv),
            jq: DMatrix::zeros(nv, nv),
            jv: DMatrix::zeros(nv, nv),
            q_mid: DVector::zeros(model.nq),
            v_mid: DVector::zeros(nv),
            w: DVector::zeros(nv),
            x2: DVector::zeros(nx),
        }
    }
}

impl<T: Scalar> Default for HybridWorkspace<T> {
    fn default() -> Self {
        let m = || DMatrix::zeros(0, 0);
        let v = || DVector::zeros(0);
        Self {
            flow_dx: m(),
            flow_dtau: m(),
            saltation: m(),
            saltation_dtau: m(),
            reset_dx: m(),
            guard_dx: v(),
            guard_dtau: v(),
            f_minus: v(),
            f_plus: v(),
            v_plus: v(),
            step_a: m(),
            step_b: m(),
            q_next: v(),
            v_next: v(),
            a_pre: m(),
            b_pre: m(),
            m6: m(),
            m6b: m(),
            mu: m(),
            mu2: m(),
            jq: m(),
            jv: m(),
            q_mid: v(),
            v_mid: v(),
            w: v(),
            x2: v(),
        }
    }
}
