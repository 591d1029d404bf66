//! Forward kinematics: placements, and optionally velocities and accelerations, of every body.

use crate::configuration::{base_placement, check_q, check_v, joint_local_placement};
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::Motion;
use nalgebra::{DVector, Vector3};

/// Base twist (base frame) from `v[0..6]`.
#[inline(always)]
pub(crate) fn base_motion<T: Scalar>(v: &DVector<T>) -> Motion<T> {
    Motion::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    )
}

/// Placements of every body at `q` (len nq).
///
/// Fills `data.kinematics.local` (`parent_M_body`; entry 0 is `world_M_base`) and
/// `data.kinematics.world` (`world_M_body`).
pub fn forward_kinematics<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_q(model, q)?;
    let kin = &mut data.kinematics;
    let base = base_placement(q)?;
    kin.local[0] = base;
    kin.world[0] = base;
    for k in 1..model.nbodies() {
        let m = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
        kin.local[k] = m;
        kin.world[k] = kin.world[model.parent[k]] * m;
    }
    Ok(())
}

/// Placements, body twists and body accelerations at `(q, v, a)` (lengths nq, nv, nv).
///
/// Besides what [`forward_kinematics`] fills, writes `data.kinematics.velocity` (twist of each
/// body in its own frame) and `data.kinematics.acceleration` (spatial acceleration of each body in
/// its own frame, gravity not included). With `a = 0` the accelerations are the velocity-product
/// terms that give `J̇ v`.
pub fn forward_kinematics_acceleration<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    a: Option<&DVector<T>>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_q(model, q)?;
    check_v(model, "v", v)?;
    if let Some(a) = a {
        check_v(model, "a", a)?;
    }
    let kin = &mut data.kinematics;
    let base = base_placement(q)?;
    kin.local[0] = base;
    kin.world[0] = base;
    kin.velocity[0] = base_motion(v);
    kin.acceleration[0] = a.map_or(Motion::zero(), base_motion);
    for k in 1..model.nbodies() {
        let p = model.parent[k];
        let m = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
        kin.local[k] = m;
        kin.world[k] = kin.world[p] * m;
        let axis = model.joint_axis[k];
        let iv = Model::<T>::v_index(k);
        let vj = Motion::new(Vector3::zeros(), axis * v[iv]);
        let vk = m.act_inv_motion(&kin.velocity[p]) + vj;
        let mut ak = m.act_inv_motion(&kin.acceleration[p]) + vk.cross(&vj);
        if let Some(a) = a {
            ak.angular += axis * a[iv];
        }
        kin.velocity[k] = vk;
        kin.acceleration[k] = ak;
    }
    Ok(())
}

/// World placements from `data.kinematics.local`, as [`forward_kinematics`] composes them.
pub(crate) fn world_from_local<T: Scalar>(model: &Model<T>, data: &mut Data<T>) {
    let kin = &mut data.kinematics;
    kin.world[0] = kin.local[0];
    for k in 1..model.nbodies() {
        kin.world[k] = kin.world[model.parent[k]] * kin.local[k];
    }
}

/// Completes the kinematics from `data.kinematics.{local, velocity}` already set at `(q, v)` by
/// RNEA (e.g. [`crate::nonlinear_effects`]): world placements and the zero-q̈ accelerations that
/// give `J̇ v`, without recomputing the joint placements.
pub(crate) fn complete_from_local<T: Scalar>(model: &Model<T>, data: &mut Data<T>, v: &DVector<T>) {
    let kin = &mut data.kinematics;
    kin.world[0] = kin.local[0];
    kin.acceleration[0] = Motion::zero();
    for k in 1..model.nbodies() {
        let p = model.parent[k];
        let m = kin.local[k];
        kin.world[k] = kin.world[p] * m;
        let vj = Motion::new(
            Vector3::zeros(),
            model.joint_axis[k] * v[Model::<T>::v_index(k)],
        );
        kin.acceleration[k] = m.act_inv_motion(&kin.acceleration[p]) + kin.velocity[k].cross(&vj);
    }
}
