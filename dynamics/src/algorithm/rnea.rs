//! Recursive Newton-Euler: inverse dynamics `τ = M(q) a + C(q, v) v + g(q) − Σ Jᵀ f_ext`.
//!
//! Pass 1 (forward, bodies in order): placements, body twists and accelerations with gravity
//! folded in as a fictitious upward acceleration of the base; body wrenches
//! `f = I a + v ×* I v − f_ext`. Pass 2 (backward): joint torque `τ_k = Sᵀ f_k + armature·a_k`,
//! wrench accumulated into the parent. The base rows of τ are the base wrench (base frame).

use super::kinematics::base_motion;
use crate::configuration::{base_placement, check_q, check_v, joint_local_placement};
use crate::data::{Data, Kinematics, RneaWorkspace};
use crate::error::{check_len, DynamicsError};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{Force, Motion};
use nalgebra::{DVector, Vector3};

/// Inverse dynamics at `(q, v, a)` (lengths nq, nv, nv).
///
/// Returns `data.rnea.tau` (len nv): generalized forces; rows 0..6 are the wrench on the base
/// (force, torque) in the base frame, rows 6.. the joint torques (model order), armature included.
/// Also fills `data.kinematics.{local, velocity}`.
pub fn rnea<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    check_v(model, "v", v)?;
    check_v(model, "a", a)?;
    let mut out = std::mem::take(&mut data.rnea.tau);
    let r = rnea_core(
        model,
        &mut data.kinematics,
        &mut data.rnea,
        Placements::At(q),
        Some(v),
        Some(a),
        None,
        &mut out,
    );
    data.rnea.tau = out;
    r.map(|_| &data.rnea.tau)
}

/// Inverse dynamics with external wrenches: `fext[k]` acts on body `k` and is expressed in body
/// `k`'s frame at its origin (Pinocchio's convention; len nbodies). Result in `data.rnea.tau`.
pub fn rnea_with_forces<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
    fext: &[Force<T>],
) -> Result<&'d DVector<T>, DynamicsError> {
    check_v(model, "v", v)?;
    check_v(model, "a", a)?;
    check_len("fext", model.nbodies(), fext.len())?;
    let mut out = std::mem::take(&mut data.rnea.tau);
    let r = rnea_core(
        model,
        &mut data.kinematics,
        &mut data.rnea,
        Placements::At(q),
        Some(v),
        Some(a),
        Some(fext),
        &mut out,
    );
    data.rnea.tau = out;
    r.map(|_| &data.rnea.tau)
}

/// The bias `b(q, v) = C(q, v) v + g(q)` = RNEA with zero acceleration. Returns `data.rnea.nle` (len nv).
pub fn nonlinear_effects<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    bias(model, data, Placements::At(q), v)
}

/// [`nonlinear_effects`] at the q whose placements `data.kinematics.local` already hold (as
/// [`crate::crba`], [`crate::forward_kinematics`] or RNEA leave them): the same bits, without
/// recomputing the joint placements (a simulator step needs M(q) and b(q, v) at one q).
pub fn nonlinear_effects_at_placements<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    v: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    bias(model, data, Placements::Given, v)
}

fn bias<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    placements: Placements<'_, T>,
    v: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    check_v(model, "v", v)?;
    let mut out = std::mem::take(&mut data.rnea.nle);
    let r = rnea_core(
        model,
        &mut data.kinematics,
        &mut data.rnea,
        placements,
        Some(v),
        None,
        None,
        &mut out,
    );
    data.rnea.nle = out;
    r.map(|_| &data.rnea.nle)
}

/// Where RNEA's placements come from: computed at q, or already in `data.kinematics.local`.
#[derive(Clone, Copy)]
enum Placements<'a, T: Scalar> {
    At(&'a DVector<T>),
    Given,
}

/// The gravity torques `g(q)`. Returns `data.rnea.gravity` (len nv).
pub fn gravity_torques<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
) -> Result<&'d DVector<T>, DynamicsError> {
    let mut out = std::mem::take(&mut data.rnea.gravity);
    let r = rnea_core(
        model,
        &mut data.kinematics,
        &mut data.rnea,
        Placements::At(q),
        None,
        None,
        None,
        &mut out,
    );
    data.rnea.gravity = out;
    r.map(|_| &data.rnea.gravity)
}

#[allow(clippy::too_many_arguments)]
fn rnea_core<T: Scalar>(
    model: &Model<T>,
    kin: &mut Kinematics<T>,
    ws: &mut RneaWorkspace<T>,
    placements: Placements<'_, T>,
    v: Option<&DVector<T>>,
    a: Option<&DVector<T>>,
    fext: Option<&[Force<T>]>,
    tau: &mut DVector<T>,
) -> Result<(), DynamicsError> {
    if kin.local.len() != model.nbodies() || ws.force.len() != model.nbodies() {
        return Err(DynamicsError::DataMismatch);
    }
    check_len("tau", model.nv, tau.len())?;
    let base = match placements {
        Placements::At(q) => {
            check_q(model, q)?;
            let base = base_placement(q)?;
            kin.local[0] = base;
            base
        }
        Placements::Given => kin.local[0],
    };
    let v0 = v.map_or(Motion::zero(), base_motion);
    let mut a0 = a.map_or(Motion::zero(), base_motion);
    a0.linear -= base.rotation.tr_mul(&model.gravity);
    kin.velocity[0] = v0;
    ws.acceleration_gf[0] = a0;
    let y0 = &model.body_inertia[0];
    let mut f0 = y0.mul_motion(&a0);
    if v.is_some() {
        f0 += v0.cross_force(&y0.mul_motion(&v0));
    }
    if let Some(fe) = fext {
        f0 -= fe[0];
    }
    ws.force[0] = f0;
    for k in 1..model.nbodies() {
        let p = model.parent[k];
        let m = match placements {
            Placements::At(q) => {
                let m = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
                kin.local[k] = m;
                m
            }
            Placements::Given => kin.local[k],
        };
        let axis = model.joint_axis[k];
        let iv = Model::<T>::v_index(k);
        let y = &model.body_inertia[k];
        let mut ak = m.act_inv_motion(&ws.acceleration_gf[p]);
        if let Some(a) = a {
            ak.angular += axis * a[iv];
        }
        let mut fk;
        if let Some(v) = v {
            let vj = Motion::new(Vector3::zeros(), axis * v[iv]);
            let vk = m.act_inv_motion(&kin.velocity[p]) + vj;
            ak += vk.cross(&vj);
            kin.velocity[k] = vk;
            fk = y.mul_motion(&ak) + vk.cross_force(&y.mul_motion(&vk));
        } else {
            kin.velocity[k] = Motion::zero();
            fk = y.mul_motion(&ak);
        }
        if let Some(fe) = fext {
            fk -= fe[k];
        }
        ws.acceleration_gf[k] = ak;
        ws.force[k] = fk;
    }
    for k in (1..model.nbodies()).rev() {
        let iv = Model::<T>::v_index(k);
        let fk = ws.force[k];
        let mut t = model.joint_axis[k].dot(&fk.angular);
        if let Some(a) = a {
            t += model.armature[iv] * a[iv];
        }
        tau[iv] = t;
        let p = model.parent[k];
        let fp = kin.local[k].act_force(&fk);
        ws.force[p] += fp;
    }
    let f0 = ws.force[0];
    for i in 0..3 {
        tau[i] = f0.linear[i];
        tau[3 + i] = f0.angular[i];
    }
    Ok(())
}
