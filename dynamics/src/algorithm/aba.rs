//! Articulated Body Algorithm: forward dynamics `q̈ = M⁻¹(τ − b(q, v) + Σ Jᵀ f_ext)` in O(n).
//!
//! Pass 1 (forward): placements, body twists, velocity-product accelerations `c = v × S q̇`,
//! rigid inertias and bias wrenches `pA = v ×* I v − f_ext`. Pass 2 (backward): articulated
//! inertias `IA` and biases projected through each joint (`U = IA S`, `D = Sᵀ U + armature`) into
//! the parent. Pass 3 (forward): base acceleration from `IA_0 a_0 = τ_base − pA_0` with gravity
//! folded in, then joint accelerations. The base solve is done with gravity removed and gravity
//! (base frame) added back to the base's linear acceleration, as Pinocchio does.

use super::kinematics::base_motion;
use crate::configuration::{base_placement, check_q, check_v, joint_local_placement};
use crate::data::Data;
use crate::error::{check_len, DynamicsError};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Motion};
use nalgebra::{DVector, Vector3, Vector6};

/// Forward dynamics at `(q, v, τ)` (lengths nq, nv, nv; τ rows 0..6 are a wrench applied to the
/// base in the base frame, usually zero).
///
/// Returns `data.aba.ddq` (len nv): base acceleration (d/dt of the base-frame twist), joint
/// accelerations. Also fills `data.kinematics.{local, velocity}`.
pub fn aba<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    aba_core(model, data, q, v, tau, None)?;
    Ok(&data.aba.ddq)
}

/// [`aba`] with external wrenches: `fext[k]` acts on body `k`, expressed in its frame at its
/// origin (len nbodies). Result in `data.aba.ddq`.
pub fn aba_with_forces<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    fext: &[Force<T>],
) -> Result<&'d DVector<T>, DynamicsError> {
    check_len("fext", model.nbodies(), fext.len())?;
    aba_core(model, data, q, v, tau, Some(fext))?;
    Ok(&data.aba.ddq)
}

fn aba_core<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    fext: Option<&[Force<T>]>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_q(model, q)?;
    check_v(model, "v", v)?;
    check_v(model, "tau", tau)?;
    let kin = &mut data.kinematics;
    let ws = &mut data.aba;
    let nb = model.nbodies();

    // Pass 1.
    let base = base_placement(q)?;
    kin.local[0] = base;
    let v0 = base_motion(v);
    kin.velocity[0] = v0;
    let y0 = &model.body_inertia[0];
    ws.inertia[0] = y0.to_matrix();
    let mut p0 = v0.cross_force(&y0.mul_motion(&v0));
    if let Some(fe) = fext {
        p0 -= fe[0];
    }
    ws.bias[0] = p0;
    for k in 1..nb {
        let p = model.parent[k];
        let m = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
        kin.local[k] = m;
        let iv = Model::<T>::v_index(k);
        let vj = Motion::new(Vector3::zeros(), model.joint_axis[k] * v[iv]);
        let vk = m.act_inv_motion(&kin.velocity[p]) + vj;
        kin.velocity[k] = vk;
        ws.c[k] = vk.cross(&vj);
        let y = &model.body_inertia[k];
        ws.inertia[k] = y.to_matrix();
        let mut pk = vk.cross_force(&y.mul_motion(&vk));
        if let Some(fe) = fext {
            pk -= fe[k];
        }
        ws.bias[k] = pk;
    }

    // Pass 2.
    for k in (1..nb).rev() {
        let iv = Model::<T>::v_index(k);
        let axis = model.joint_axis[k];
        let ia = ws.inertia[k];
        // U = IA S with S = (0, axis): the angular columns times the axis.
        let u_vec: Vector6<T> = ia.fixed_columns::<3>(3) * axis;
        let d = axis.x * u_vec[3] + axis.y * u_vec[4] + axis.z * u_vec[5] + model.armature[iv];
        if d <= T::zero() {
            // A massless subtree on a joint without armature: M is singular.
            return Err(DynamicsError::SingularMassMatrix);
        }
        let d_inv = T::one() / d;
        let pk = ws.bias[k];
        let u = tau[iv] - axis.dot(&pk.angular);
        ws.u_vec[k] = u_vec;
        ws.d_inv[k] = d_inv;
        ws.u[k] = u;
        let ia_a = ia - u_vec * (u_vec.transpose() * d_inv);
        let ck = ws.c[k].to_vector();
        let pa = pk.to_vector() + ia_a * ck + u_vec * (u * d_inv);
        let p = model.parent[k];
        let m = &kin.local[k];
        let add = m.act_symmetric6(&ia_a);
        ws.inertia[p] += add;
        let fp = m.act_force(&Force::from_vector(&pa));
        ws.bias[p] += fp;
    }

    // Pass 3.
    let rhs = Vector6::new(tau[0], tau[1], tau[2], tau[3], tau[4], tau[5]) - ws.bias[0].to_vector();
    let chol = nalgebra::Cholesky::new(ws.inertia[0]).ok_or(DynamicsError::SingularMassMatrix)?;
    let a0 = Motion::from_vector(&chol.solve(&rhs));
    ws.acceleration_gf[0] = a0;
    let g = base.rotation.tr_mul(&model.gravity);
    for i in 0..3 {
        ws.ddq[i] = a0.linear[i] + g[i];
        ws.ddq[3 + i] = a0.angular[i];
    }
    for k in 1..nb {
        let p = model.parent[k];
        let iv = Model::<T>::v_index(k);
        let ap = kin.local[k].act_inv_motion(&ws.acceleration_gf[p]) + ws.c[k];
        let qdd = (ws.u[k] - ws.u_vec[k].dot(&ap.to_vector())) * ws.d_inv[k];
        ws.ddq[iv] = qdd;
        let mut ak = ap;
        ak.angular += model.joint_axis[k] * qdd;
        ws.acceleration_gf[k] = ak;
    }
    Ok(())
}
