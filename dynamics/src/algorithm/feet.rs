//! Foot kinematics: positions, velocities, world-aligned Jacobians and `J̇ v` of the foot sphere
//! centres. Foot `i` is `model.feet[i]` (SDK leg `i` on the A1). The contact point is the centre
//! minus the radius along world z, so foot height = `position[i].z − radius`.

use super::kinematics::{forward_kinematics, forward_kinematics_acceleration, world_from_local};
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::{DVector, Vector3};

/// Foot positions at `q` (len nq).
///
/// Returns `data.feet.position` (world frame, sphere centres, m); also fills
/// `data.feet.position_in_base` (relative to the base origin, base frame: the leg FK an estimator
/// needs) and the placements of [`forward_kinematics`].
pub fn foot_positions<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
) -> Result<&'d [Vector3<T>], DynamicsError> {
    forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    Ok(&data.feet.position)
}

/// Foot heights at the contact point (sphere centre z − radius, m), written into `out` (len nfeet).
pub fn foot_heights<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    out: &mut [T],
) -> Result<(), DynamicsError> {
    crate::error::check_len("out", model.nfeet(), out.len())?;
    foot_positions(model, data, q)?;
    for (i, f) in model.feet.iter().enumerate() {
        out[i] = data.feet.position[i].z - f.radius;
    }
    Ok(())
}

/// Stacked world-aligned foot Jacobians at `q`: returns `data.feet.jacobian` (3·nfeet × nv; rows
/// `3i..3i+3` map v to the world-frame velocity of foot `i`'s sphere centre). Also fills the
/// foot positions.
pub fn foot_jacobians<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
) -> Result<&'d nalgebra::DMatrix<T>, DynamicsError> {
    forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    fill_jacobians(model, data);
    Ok(&data.feet.jacobian)
}

/// [`foot_jacobians`] at the q whose joint placements `data.kinematics.local` already hold (as
/// [`crate::crba`] or RNEA leave them): the same bits, without recomputing them.
pub fn foot_jacobians_at_placements<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
) -> Result<&'d nalgebra::DMatrix<T>, DynamicsError> {
    data.check(model)?;
    world_from_local(model, data);
    fill_positions(model, data);
    fill_jacobians(model, data);
    Ok(&data.feet.jacobian)
}

/// Everything about the feet at `(q, v)` in one pass: positions, velocities (world frame, m/s,
/// `data.feet.velocity`), Jacobians (`data.feet.jacobian`) and `J̇ v` (`data.feet.drift`, world
/// frame, m/s², 3 per foot). What a simulator or a stance controller calls once per step.
pub fn foot_kinematics<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<(), DynamicsError> {
    forward_kinematics_acceleration(model, data, q, v, None)?;
    fill_positions(model, data);
    fill_velocities_and_drift(model, data);
    fill_jacobians(model, data);
    Ok(())
}

/// Foot velocities at `(q, v)`: returns `data.feet.velocity` (world frame, m/s); also fills
/// positions and `J̇ v` (`data.feet.drift`).
pub fn foot_velocities<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<&'d [Vector3<T>], DynamicsError> {
    forward_kinematics_acceleration(model, data, q, v, None)?;
    fill_positions(model, data);
    fill_velocities_and_drift(model, data);
    Ok(&data.feet.velocity)
}

/// Leg kinematics relative to the base, for an estimator: at `(q, v)` (lengths nq, nv; the base
/// part of q only sets the world placement, the base part of v is ignored) fills
/// `data.feet.position_in_base` (foot centre relative to the base origin, base frame, m),
/// `data.feet.velocity_in_base` (its rate from joint motion only, base frame, m/s) and
/// `data.feet.jacobian_in_base` (3·nfeet × nv, base columns zero), besides the world quantities
/// of [`foot_jacobians`].
pub fn foot_kinematics_in_base<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<(), DynamicsError> {
    crate::configuration::check_v(model, "v", v)?;
    forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    fill_jacobians(model, data);
    let rot = data.kinematics.world[0].rotation;
    let feet = &mut data.feet;
    feet.jacobian_in_base.fill(T::zero());
    for (i, f) in model.feet.iter().enumerate() {
        let mut vel = Vector3::zeros();
        for &j in f.support.iter().filter(|&&j| j >= 6) {
            let col = Vector3::new(
                feet.jacobian[(3 * i, j)],
                feet.jacobian[(3 * i + 1, j)],
                feet.jacobian[(3 * i + 2, j)],
            );
            let col_b = rot.tr_mul(&col);
            for r in 0..3 {
                feet.jacobian_in_base[(3 * i + r, j)] = col_b[r];
            }
            vel += col_b * v[j];
        }
        feet.velocity_in_base[i] = vel;
    }
    Ok(())
}

pub(crate) fn fill_positions<T: Scalar>(model: &Model<T>, data: &mut Data<T>) {
    let kin = &data.kinematics;
    for (i, f) in model.feet.iter().enumerate() {
        let p = kin.world[f.body].act_point(&f.position);
        data.feet.position[i] = p;
        data.feet.position_in_base[i] = kin.world[0].act_inv_point(&p);
    }
}

/// Needs `forward_kinematics_acceleration` with `a = None`.
pub(crate) fn fill_velocities_and_drift<T: Scalar>(model: &Model<T>, data: &mut Data<T>) {
    let kin = &data.kinematics;
    for (i, f) in model.feet.iter().enumerate() {
        let (v, a) = (&kin.velocity[f.body], &kin.acceleration[f.body]);
        let r = &f.position;
        let vp = v.linear + v.angular.cross(r);
        let ap = a.linear + a.angular.cross(r) + v.angular.cross(&vp);
        let rot = &kin.world[f.body].rotation;
        data.feet.velocity[i] = rot * vp;
        let d = rot * ap;
        for c in 0..3 {
            data.feet.drift[3 * i + c] = d[c];
        }
    }
}

/// Needs the world placements and `fill_positions`.
pub(crate) fn fill_jacobians<T: Scalar>(model: &Model<T>, data: &mut Data<T>) {
    let jac = &mut data.feet.jacobian;
    jac.fill(T::zero());
    for (i, f) in model.feet.iter().enumerate() {
        let rows = 3 * i;
        super::points::columns(
            model,
            &data.kinematics,
            f.body,
            &data.feet.position[i],
            |j, col| {
                for r in 0..3 {
                    jac[(rows + r, j)] = col[r];
                }
            },
        );
    }
}

/// Converts world-frame forces at the foot centres (`forces`, 3 per foot, N, on the robot) into
/// body wrenches for [`crate::rnea_with_forces`] / [`crate::aba_with_forces`] (`fext`, len
/// nbodies, each in its body's frame at its origin; bodies without a foot get zero). Needs the
/// placements of [`crate::forward_kinematics`] at the same q. Equivalent to adding `Jᵀ f` to the
/// generalized forces.
pub fn foot_forces_to_wrenches<T: Scalar>(
    model: &Model<T>,
    data: &Data<T>,
    forces: &DVector<T>,
    fext: &mut [crate::spatial::Force<T>],
) -> Result<(), DynamicsError> {
    data.check(model)?;
    crate::error::check_len("forces", 3 * model.nfeet(), forces.len())?;
    crate::error::check_len("fext", model.nbodies(), fext.len())?;
    fext.fill(crate::spatial::Force::zero());
    for (i, f) in model.feet.iter().enumerate() {
        let fw = Vector3::new(forces[3 * i], forces[3 * i + 1], forces[3 * i + 2]);
        let fb = data.kinematics.world[f.body].rotation.tr_mul(&fw);
        fext[f.body] += crate::spatial::Force::new(fb, f.position.cross(&fb));
    }
    Ok(())
}
