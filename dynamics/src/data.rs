//! Scratch memory for the algorithms (Pinocchio's `Data`), split into one workspace per algorithm.
//!
//! Everything is sized once in [`Data::new`]; no algorithm allocates afterwards. Per-body vectors
//! are indexed by body (see [`crate::model`] for the key), quantities in a body's own joint frame
//! unless the field says "world".

use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Motion, SE3};
use nalgebra::{DMatrix, DVector, Matrix6, Vector3};

/// Placements and motion of every body (filled by [`crate::forward_kinematics`], and partly by
/// RNEA/ABA which share the first pass).
#[derive(Clone, Debug)]
pub struct Kinematics<T: Scalar> {
    /// `parent_M_body` at the current q (`local[0]` = world_M_base).
    pub local: Vec<SE3<T>>,
    /// `world_M_body` (only after [`crate::forward_kinematics`]).
    pub world: Vec<SE3<T>>,
    /// Body twist in the body frame.
    pub velocity: Vec<Motion<T>>,
    /// Body spatial acceleration in the body frame, without gravity (only after
    /// [`crate::forward_kinematics`] with an acceleration).
    pub acceleration: Vec<Motion<T>>,
}

/// Outputs of foot kinematics (foot `i` = `model.feet[i]`; SDK leg `i` for the A1).
#[derive(Clone, Debug)]
pub struct Feet<T: Scalar> {
    /// Sphere centre in the world frame, m.
    pub position: Vec<Vector3<T>>,
    /// Velocity of the sphere centre, world frame, m/s.
    pub velocity: Vec<Vector3<T>>,
    /// Sphere centre relative to the base origin, in the base frame, m (leg FK for the estimator).
    pub position_in_base: Vec<Vector3<T>>,
    /// Velocity of the sphere centre relative to the base, from joint motion only, base frame, m/s
    /// (`ṗ_rel` of a leg-odometry estimator; only after [`crate::foot_kinematics_in_base`]).
    pub velocity_in_base: Vec<Vector3<T>>,
    /// Stacked Jacobians of `position_in_base` w.r.t. v (base columns zero), base frame
    /// (only after [`crate::foot_kinematics_in_base`]).
    pub jacobian_in_base: DMatrix<T>,
    /// Stacked world-aligned Jacobians of the sphere centres: rows `3i..3i+3` for foot `i`, nv columns.
    pub jacobian: DMatrix<T>,
    /// Stacked `J̇ v` (world-aligned classical acceleration at zero q̈), 3 per foot, m/s².
    pub drift: DVector<T>,
}

/// RNEA scratch and outputs.
#[derive(Clone, Debug)]
pub struct RneaWorkspace<T: Scalar> {
    /// Body acceleration with gravity folded in (`a − g`), body frame.
    pub acceleration_gf: Vec<Motion<T>>,
    /// Body wrench transmitted by the body's joint, body frame.
    pub force: Vec<Force<T>>,
    /// Result of [`crate::rnea`]: generalized forces, len nv.
    pub tau: DVector<T>,
    /// Result of [`crate::nonlinear_effects`]: `b(q, v) = C(q, v) v + g(q)`, len nv.
    pub nle: DVector<T>,
    /// Result of [`crate::gravity_torques`]: `g(q)`, len nv.
    pub gravity: DVector<T>,
}

/// CRBA and Cholesky scratch and outputs.
#[derive(Clone, Debug)]
pub struct CrbaWorkspace<T: Scalar> {
    /// Composite inertia of each subtree, body frame (origin form).
    pub composite: Vec<crate::algorithm::crba::CompositeInertia<T>>,
    /// Result of [`crate::crba`]: the joint-space inertia matrix M (nv × nv, both triangles,
    /// armature included).
    pub mass_matrix: DMatrix<T>,
    /// Tree-sparse `M = Lᵀ D L` factor from [`crate::cholesky`]: strict lower part holds L, the
    /// diagonal holds D.
    pub ltdl: DMatrix<T>,
    /// Scratch vector of length nv.
    pub tmp: DVector<T>,
}

/// ABA scratch and outputs.
#[derive(Clone, Debug)]
pub struct AbaWorkspace<T: Scalar> {
    /// Articulated inertia of each body, body frame.
    pub inertia: Vec<Matrix6<T>>,
    /// Articulated bias force of each body, body frame.
    pub bias: Vec<Force<T>>,
    /// Velocity-product acceleration `c = v × S q̇` of each body.
    pub c: Vec<Motion<T>>,
    /// `U = IA S` per body.
    pub u_vec: Vec<nalgebra::Vector6<T>>,
    /// `D⁻¹ = 1/(Sᵀ U + armature)` per body.
    pub d_inv: Vec<T>,
    /// `u = τ − Sᵀ pA` per body.
    pub u: Vec<T>,
    /// Body acceleration with gravity folded in, body frame.
    pub acceleration_gf: Vec<Motion<T>>,
    /// Result of [`crate::aba`]: q̈, len nv.
    pub ddq: DVector<T>,
}

/// Stance-dynamics and impact-map scratch and outputs.
#[derive(Clone, Debug)]
pub struct ContactWorkspace<T: Scalar> {
    /// Active Jacobian rows (top `3k` rows used, k = number of stance feet), nv columns.
    pub jacobian: DMatrix<T>,
    /// Column k: row k of `Z = J L⁻¹ D^{-1/2}` (so `G = Z Zᵀ`), nv × 3·nfeet.
    pub z: DMatrix<T>,
    /// Delassus matrix `J M⁻¹ Jᵀ`, then its Cholesky factor (top-left `3k × 3k` used).
    pub delassus: DMatrix<T>,
    /// Right-hand side / solution scratch, len `3·nfeet`.
    pub rhs: DVector<T>,
    /// Scratch, len nv.
    pub tmp: DVector<T>,
    /// `D^{-1/2}` of the mass-matrix factor, len nv.
    pub d_inv_sqrt: DVector<T>,
    /// Foot of each active row.
    pub row_foot: Vec<usize>,
    /// Result of [`crate::stance_dynamics`]: q̈, len nv.
    pub ddq: DVector<T>,
    /// Result of [`crate::stance_dynamics`]: contact force on the robot per foot, world frame,
    /// N (`3i..3i+3` for foot i; zero for swing feet).
    pub force: DVector<T>,
    /// Result of [`crate::impact_map`]: post-impact velocity v⁺, len nv.
    pub v_plus: DVector<T>,
    /// Result of [`crate::impact_map`]: impulse on the robot per foot, world frame, N·s
    /// (`3i..3i+3` for foot i; zero for feet not in the set).
    pub impulse: DVector<T>,
}

/// Outputs of the controller helpers ([`crate::stand_torques`], [`crate::centroidal`]).
#[derive(Clone, Debug)]
pub struct HelpersWorkspace<T: Scalar> {
    /// Stand torques: generalized forces (len nv, base rows hold the unbalanced base wrench
    /// residual `g_base − J_baseᵀ λ`, zero when the stance set can hold the pose).
    pub stand_tau: DVector<T>,
    /// Stand contact forces on the robot, world frame, 3 per foot, N.
    pub stand_force: DVector<T>,
    /// Total mass, kg.
    pub mass: T,
    /// Centre of mass, world frame, m.
    pub com: Vector3<T>,
    /// Composite rotational inertia about the CoM, world axes, kg·m².
    pub inertia_com: nalgebra::Matrix3<T>,
    /// Linear momentum, world frame, kg·m/s.
    pub linear_momentum: Vector3<T>,
    /// Angular momentum about the CoM, world axes, kg·m²/s.
    pub angular_momentum: Vector3<T>,
}

/// All scratch memory of the algorithms for one model (one per thread).
#[derive(Clone, Debug)]
pub struct Data<T: Scalar = f64> {
    /// Placements and motion of the bodies.
    pub kinematics: Kinematics<T>,
    /// Foot positions, velocities, Jacobians.
    pub feet: Feet<T>,
    /// RNEA.
    pub rnea: RneaWorkspace<T>,
    /// CRBA and Cholesky.
    pub crba: CrbaWorkspace<T>,
    /// ABA.
    pub aba: AbaWorkspace<T>,
    /// Stance dynamics and impact map.
    pub contact: ContactWorkspace<T>,
    /// Stand torques and centroidal quantities.
    pub helpers: HelpersWorkspace<T>,
    /// RNEA and ABA derivatives.
    pub derivatives: crate::derivative_data::DerivativeWorkspace<T>,
    /// Stance-dynamics and impact-map derivatives.
    pub contact_derivatives: crate::derivative_data::ContactDerivativeWorkspace<T>,
    /// Flow Jacobians, saltation matrices, step linearisations.
    pub hybrid: crate::derivative_data::HybridWorkspace<T>,
}

impl<T: Scalar> Data<T> {
    /// Checks that this `Data` has the sizes of `model` (a `Data` built for another model is a
    /// typed error, not an out-of-bounds panic).
    #[inline(always)]
    pub fn check(&self, model: &Model<T>) -> Result<(), crate::error::DynamicsError> {
        if self.kinematics.local.len() == model.nbodies()
            && self.rnea.tau.len() == model.nv
            && self.feet.position.len() == model.nfeet()
        {
            Ok(())
        } else {
            Err(crate::error::DynamicsError::DataMismatch)
        }
    }

    /// Allocates every buffer for `model`.
    pub fn new(model: &Model<T>) -> Self {
        let (nb, nv, nf) = (model.nbodies(), model.nv, model.nfeet());
        let zv = || DVector::zeros(nv);
        Self {
            kinematics: Kinematics {
                local: vec![SE3::identity(); nb],
                world: vec![SE3::identity(); nb],
                velocity: vec![Motion::zero(); nb],
                acceleration: vec![Motion::zero(); nb],
            },
            feet: Feet {
                position: vec![Vector3::zeros(); nf],
                velocity: vec![Vector3::zeros(); nf],
                position_in_base: vec![Vector3::zeros(); nf],
                velocity_in_base: vec![Vector3::zeros(); nf],
                jacobian_in_base: DMatrix::zeros(3 * nf, nv),
                jacobian: DMatrix::zeros(3 * nf, nv),
                drift: DVector::zeros(3 * nf),
            },
            rnea: RneaWorkspace {
                acceleration_gf: vec![Motion::zero(); nb],
                force: vec![Force::zero(); nb],
                tau: zv(),
                nle: zv(),
                gravity: zv(),
            },
            crba: CrbaWorkspace {
                composite: vec![crate::algorithm::crba::CompositeInertia::zero(); nb],
                mass_matrix: DMatrix::zeros(nv, nv),
                ltdl: DMatrix::zeros(nv, nv),
                tmp: zv(),
            },
            aba: AbaWorkspace {
                inertia: vec![Matrix6::zeros(); nb],
                bias: vec![Force::zero(); nb],
                c: vec![Motion::zero(); nb],
                u_vec: vec![nalgebra::Vector6::zeros(); nb],
                d_inv: vec![T::zero(); nb],
                u: vec![T::zero(); nb],
                acceleration_gf: vec![Motion::zero(); nb],
                ddq: zv(),
            },
            contact: ContactWorkspace {
                jacobian: DMatrix::zeros(3 * nf, nv),
                z: DMatrix::zeros(nv, 3 * nf),
                delassus: DMatrix::zeros(3 * nf, 3 * nf),
                rhs: DVector::zeros(3 * nf),
                tmp: zv(),
                d_inv_sqrt: zv(),
                row_foot: vec![0; 3 * nf],
                ddq: zv(),
                force: DVector::zeros(3 * nf),
                v_plus: zv(),
                impulse: DVector::zeros(3 * nf),
            },
            helpers: HelpersWorkspace {
                stand_tau: zv(),
                stand_force: DVector::zeros(3 * nf),
                mass: T::zero(),
                com: Vector3::zeros(),
                inertia_com: nalgebra::Matrix3::zeros(),
                linear_momentum: Vector3::zeros(),
                angular_momentum: Vector3::zeros(),
            },
            derivatives: crate::derivative_data::DerivativeWorkspace::new(model),
            contact_derivatives: crate::derivative_data::ContactDerivativeWorkspace::new(model),
            hybrid: crate::derivative_data::HybridWorkspace::new(model),
        }
    }
}
