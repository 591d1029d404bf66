//! The single-rigid-body model (Di Carlo et al. 2018) both baselines plan with.
//!
//! State (13): x = [roll, pitch, yaw, p (3, world), ω (3, world), v (3, world), g], with the
//! constant gravity state g = −9.81 so that the affine gravity term sits inside A. Inputs: the
//! ground reaction force on each of the four feet, world frame (12). Linearised about the
//! current yaw only (roll, pitch small):
//!
//! - d(rpy)/dt = R_z(ψ)ᵀ ω
//! - dp/dt = v
//! - dω/dt = I_w⁻¹ Σ r_i × f_i, with I_w = R_z I_body R_zᵀ and r_i = foot_i − p
//! - dv/dt = Σ f_i / m + g e_z

use nalgebra::{Matrix3, SMatrix, Vector3};

/// States of the SRBD.
pub const NX: usize = 13;
/// Inputs (3 forces × 4 feet).
pub const NU: usize = 12;
/// Index of the gravity state.
pub const G_STATE: usize = 12;

/// The rigid body's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Mass, kg.
    pub mass: f64,
    /// Inertia about the CoM in base axes, kg·m².
    pub inertia: Matrix3<f64>,
}

impl Body {
    /// The A1 as one rigid body: the model's total mass and its composite inertia at the stand
    /// pose (from `dynamics::centroidal`), so the SRBD is the robot the simulator simulates.
    pub fn a1() -> Result<Self, crate::ControlError> {
        let model = dynamics::Model::a1().map_err(|_| crate::ControlError::Model("A1 model"))?;
        let mut data = dynamics::Data::new(&model);
        let map = dynamics::MotorMap::new(&model).map_err(|_| crate::ControlError::Model("motor map"))?;
        let q = dynamics::stand_configuration(&model, &mut data, &map, &robot::STAND_POSE)?;
        let v = nalgebra::DVector::zeros(model.nv);
        let h = dynamics::centroidal(&model, &mut data, &q, &v)?;
        // q is level with yaw 0, so world axes are base axes.
        Ok(Self { mass: h.mass, inertia: h.inertia_com })
    }
}

/// Rotation about z by `yaw`.
pub fn rot_z(yaw: f64) -> Matrix3<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Skew matrix: skew(a) b = a × b.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Continuous-time (A, B) at yaw `yaw` with lever arms `r[i] = foot_i − p` (world).
pub fn continuous(body: &Body, yaw: f64, r: &[Vector3<f64>; 4]) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>) {
    let rz = rot_z(yaw);
    let mut a = SMatrix::<f64, NX, NX>::zeros();
    a.fixed_view_mut::<3, 3>(0, 6).copy_from(&rz.transpose());
    a.fixed_view_mut::<3, 3>(3, 9).copy_from(&Matrix3::identity());
    a[(11, G_STATE)] = 1.0;
    let iw = rz * body.inertia * rz.transpose();
    // A1 inertia is positive definite; a singular one (bad settings) gives zeros, not NaN.
    let iw_inv = iw.try_inverse().unwrap_or_else(Matrix3::zeros);
    let mut b = SMatrix::<f64, NX, NU>::zeros();
    for (i, ri) in r.iter().enumerate() {
        b.fixed_view_mut::<3, 3>(6, 3 * i).copy_from(&(iw_inv * skew(ri)));
        b.fixed_view_mut::<3, 3>(9, 3 * i).copy_from(&(Matrix3::identity() / body.mass));
    }
    (a, b)
}

/// Exact zero-order-hold discretisation: exp([[A, B], [0, 0]]·dt) = [[Ad, Bd], [0, I]].
pub fn discretise(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, NU>,
    dt: f64,
) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>) {
    let mut m = SMatrix::<f64, { NX + NU }, { NX + NU }>::zeros();
    m.fixed_view_mut::<NX, NX>(0, 0).copy_from(&(a * dt));
    m.fixed_view_mut::<NX, NU>(0, NX).copy_from(&(b * dt));
    let e = m.exp();
    (e.fixed_view::<NX, NX>(0, 0).into_owned(), e.fixed_view::<NX, NU>(0, NX).into_owned())
}
