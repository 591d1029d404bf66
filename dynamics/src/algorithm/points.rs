//! Kinematics of a point fixed to a body: its world-aligned Jacobian, for contact points that are
//! not feet (a trunk corner, a knee) and, through [`point_jacobian_columns`], for the feet
//! themselves (one implementation of the column rule).
//!
//! Only the velocity indices of the body's *support* move the point: the base's 0..6 and the
//! joints on the chain from the body to the root (`Model::support`). The other columns are zero,
//! which is the sparsity a contact solver exploits (a point on the trunk moves with the base
//! only; a point on a leg with the base and that leg's joints up to its body).

use crate::data::{Data, Kinematics};
use crate::error::{check_len, DynamicsError};
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::skew;
use nalgebra::{Dim, Matrix, StorageMut, Vector3, U3};

/// Columns of the world-aligned Jacobian of the point at world position `point` fixed to `body`:
/// calls `column(j, ∂ṗ/∂v_j)` (world frame) for each velocity index `j` of the body's support —
/// the six base columns first (linear, then angular), then the joints from `body` up to the root.
/// Columns outside the support are zero and not visited.
///
/// Needs the world placements of [`crate::forward_kinematics`] at the same q (every foot and
/// dynamics call that runs kinematics leaves them). Allocates nothing; `body` must be a body of
/// `model` (it indexes the placements).
#[inline]
pub fn point_jacobian_columns<T: Scalar>(
    model: &Model<T>,
    data: &Data<T>,
    body: usize,
    point: &Vector3<T>,
    column: impl FnMut(usize, Vector3<T>),
) {
    columns(model, &data.kinematics, body, point, column);
}

/// [`point_jacobian_columns`] on the placements alone (the feet's Jacobian fill borrows the rest
/// of `Data` mutably meanwhile).
#[inline]
pub(crate) fn columns<T: Scalar>(
    model: &Model<T>,
    kin: &Kinematics<T>,
    body: usize,
    point: &Vector3<T>,
    mut column: impl FnMut(usize, Vector3<T>),
) {
    let base = &kin.world[0];
    // Base linear velocity is in the base frame: every point moves with R v.
    for c in 0..3 {
        column(c, base.rotation.column(c).into_owned());
    }
    // Base angular velocity (base frame): ṗ = R ω × (p − p_base) = −[p − p_base]× R ω.
    let ang = -(skew(&(point - base.translation)) * base.rotation);
    for c in 0..3 {
        column(3 + c, ang.column(c).into_owned());
    }
    let mut k = body;
    while k != 0 {
        let w = &kin.world[k];
        let axis = w.rotation * model.joint_axis[k];
        column(Model::<T>::v_index(k), axis.cross(&(point - w.translation)));
        k = model.parent[k];
    }
}

/// World-aligned Jacobian (3 × nv) of the point at world position `point` fixed to `body`,
/// written into `jacobian` (zero outside the body's support). Needs the placements of
/// [`crate::forward_kinematics`] at the same q. Allocates nothing.
pub fn point_jacobian<T: Scalar, C: Dim, S: StorageMut<T, U3, C>>(
    model: &Model<T>,
    data: &Data<T>,
    body: usize,
    point: &Vector3<T>,
    jacobian: &mut Matrix<T, U3, C, S>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_len("jacobian columns", model.nv, jacobian.ncols())?;
    if body >= model.nbodies() {
        return Err(DynamicsError::BadBody(body));
    }
    jacobian.fill(T::zero());
    point_jacobian_columns(model, data, body, point, |j, col| {
        jacobian.set_column(j, &col)
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{forward_kinematics, integrate, neutral};
    use nalgebra::{DVector, Matrix3xX};

    /// A tilted, bent configuration, so that no column is trivially zero or axis-aligned.
    fn bent(model: &Model) -> DVector<f64> {
        let mut q = neutral(model);
        q[2] = 0.3;
        let quat = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5);
        (q[3], q[4], q[5], q[6]) = (quat.i, quat.j, quat.k, quat.w);
        for j in 7..model.nq {
            q[j] = 0.4 * ((j as f64) * 1.3).sin() - if (j - 7) % 3 == 2 { 1.4 } else { 0.0 };
        }
        q
    }

    #[test]
    fn every_collision_point_jacobian_matches_finite_differences_and_its_support() {
        let model = Model::a1().unwrap();
        let mut data = Data::new(&model);
        let q = bent(&model);
        let world_point = |data: &mut Data, q: &DVector<f64>, body: usize, local: &Vector3<f64>| {
            forward_kinematics(&model, data, q).unwrap();
            data.kinematics.world[body].act_point(local)
        };
        let (h, mut q_step) = (1e-6, q.clone());
        let mut jac = Matrix3xX::zeros(model.nv);
        for point in model.a1_collision_points().unwrap() {
            let p = world_point(&mut data, &q, point.body, &point.position);
            point_jacobian(&model, &data, point.body, &p, &mut jac).unwrap();
            for j in 0..model.nv {
                let mut dv = DVector::zeros(model.nv);
                dv[j] = h;
                integrate(&model, &q, &dv, &mut q_step).unwrap();
                let plus = world_point(&mut data, &q_step, point.body, &point.position);
                dv[j] = -h;
                integrate(&model, &q, &dv, &mut q_step).unwrap();
                let minus = world_point(&mut data, &q_step, point.body, &point.position);
                let fd = (plus - minus) / (2.0 * h);
                let col = jac.column(j);
                assert!(
                    (fd - col).norm() < 1e-7,
                    "{} column {j}: {col} vs {fd}",
                    point.name
                );
                if !point.support.contains(&j) {
                    assert!(
                        col.iter().all(|x| *x == 0.0),
                        "{} column {j} outside the support",
                        point.name
                    );
                }
            }
        }
    }

    #[test]
    fn the_foot_jacobian_is_the_point_jacobian_of_the_foot_centre() {
        let model = Model::a1().unwrap();
        let mut data = Data::new(&model);
        let q = bent(&model);
        crate::foot_jacobians(&model, &mut data, &q).unwrap();
        let mut jac = Matrix3xX::zeros(model.nv);
        for (i, f) in model.feet.iter().enumerate() {
            point_jacobian(&model, &data, f.body, &data.feet.position[i], &mut jac).unwrap();
            assert_eq!(jac, data.feet.jacobian.rows(3 * i, 3), "foot {i}");
        }
        let p = Vector3::zeros();
        assert_eq!(
            point_jacobian(&model, &data, model.nbodies(), &p, &mut jac),
            Err(DynamicsError::BadBody(model.nbodies()))
        );
        let mut narrow = Matrix3xX::zeros(model.nv - 1);
        assert!(point_jacobian(&model, &data, 0, &p, &mut narrow).is_err());
    }
}
