//! Helpers for standing: gravity-compensating torques for a stance set, and the stand pose.

use super::contact::StanceSet;
use super::feet::{fill_jacobians, fill_positions};
use super::kinematics::forward_kinematics;
use crate::algorithm::rnea::gravity_torques;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::{Model, MotorMap};
use crate::scalar::{cst, Scalar};
use nalgebra::{DVector, Matrix6, Vector6};

/// Torques that hold the robot still at `q` (len nq, v = 0) on the feet of `stance`.
///
/// Static balance is `g(q) = Sᵀ τ + Jᵀ λ`. The base rows fix λ up to the null space of `J_baseᵀ`;
/// we take the smallest forces, `λ = J_base (J_baseᵀ J_base + εI)⁻¹ g_base`, then
/// `τ = g_joints − J_jointsᵀ λ` (swing legs simply hold their own weight).
/// Returns `data.helpers.stand_tau` (len nv): joint rows hold the torques (model order); base rows
/// hold the residual base wrench `g_base − J_baseᵀ λ`, which is zero when the stance set can hold
/// the pose (≥ 3 feet not on a line), non-zero otherwise (e.g. one or two point feet).
/// The forces are in `data.helpers.stand_force` (world frame, 3 per foot, N).
pub fn stand_torques<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    stance: StanceSet,
) -> Result<&'d DVector<T>, DynamicsError> {
    stance.check(model)?;
    gravity_torques(model, data, q)?;
    forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    fill_jacobians(model, data);
    let jac = &data.feet.jacobian;
    let g = &data.rnea.gravity;
    // A = J_baseᵀ (6 × 3k) restricted to stance rows; A Aᵀ = Σ rows (J_row,base)ᵀ (J_row,base).
    let mut aat = Matrix6::<T>::identity() * cst::<T>(1e-10);
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        for a in 0..3 {
            let row = Vector6::from_fn(|c, _| jac[(3 * f + a, c)]);
            aat += row * row.transpose();
        }
    }
    let gb = Vector6::from_fn(|c, _| g[c]);
    let y = nalgebra::Cholesky::new(aat)
        .ok_or(DynamicsError::SingularContact)?
        .solve(&gb);
    let h = &mut data.helpers;
    h.stand_force.fill(T::zero());
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        for a in 0..3 {
            let row = 3 * f + a;
            h.stand_force[row] = (0..6).fold(T::zero(), |s, c| s + jac[(row, c)] * y[c]);
        }
    }
    for j in 0..model.nv {
        let mut s = g[j];
        for r in 0..3 * model.nfeet() {
            s -= jac[(r, j)] * h.stand_force[r];
        }
        h.stand_tau[j] = s;
    }
    Ok(&data.helpers.stand_tau)
}

/// The stand configuration for joint angles `joints` given in SDK motor order: base at x = y = 0
/// with identity orientation, its height chosen so that the lowest foot's contact point (centre −
/// radius) is at z = 0. Returns q (len nq). For the A1 pass [`robot::STAND_POSE`].
pub fn stand_configuration(
    model: &Model<f64>,
    data: &mut Data<f64>,
    map: &MotorMap,
    joints: &[f64; robot::NUM_MOTORS],
) -> Result<DVector<f64>, DynamicsError> {
    let mut q = crate::configuration::neutral(model);
    map.motors_to_q(joints, &mut q)?;
    forward_kinematics(model, data, &q)?;
    fill_positions(model, data);
    let lowest = model
        .feet
        .iter()
        .enumerate()
        .map(|(i, f)| data.feet.position[i].z - f.radius)
        .fold(f64::INFINITY, f64::min);
    q[2] = -lowest;
    Ok(q)
}
