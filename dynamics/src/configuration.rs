//! The configuration manifold: q = [p, quaternion (x, y, z, w), joints] ∈ SE(3) × ℝⁿ with tangent
//! v = [base linear, base angular (base frame), joint rates] (Pinocchio's free-flyer layout).
//!
//! `integrate(q, v) = q ⊕ v` moves the base by `world_M_base · exp6(v_base)` and adds the joint
//! part; `difference(q0, q1) = q1 ⊖ q0` is its inverse, so `integrate(q0, difference(q0, q1)) = q1`.

use crate::error::{check_len, DynamicsError};
use crate::lie::{exp6, log6, so3};
use crate::model::Model;
use crate::scalar::{cst, Scalar};
use crate::spatial::{skew, Motion, SE3};
use nalgebra::{DVector, Matrix3, Vector3, Vector4};

/// Checks that `q` has length nq.
#[inline(always)]
pub(crate) fn check_q<T: Scalar>(model: &Model<T>, q: &DVector<T>) -> Result<(), DynamicsError> {
    check_len("q", model.nq, q.len())
}

/// Checks that a tangent vector has length nv.
#[inline(always)]
pub(crate) fn check_v<T: Scalar>(
    model: &Model<T>,
    what: &'static str,
    v: &DVector<T>,
) -> Result<(), DynamicsError> {
    check_len(what, model.nv, v.len())
}

/// The base quaternion `[x, y, z, w]` of q (len ≥ 7, checked by the callers).
#[inline(always)]
pub(crate) fn base_quaternion<T: Scalar>(q: &DVector<T>) -> Vector4<T> {
    Vector4::new(q[3], q[4], q[5], q[6])
}

/// `world_M_base` of a configuration `q` (its first 7 entries: position, quaternion x, y, z, w);
/// the quaternion is normalised (a zero quaternion is an error).
#[inline]
pub fn base_placement<T: Scalar>(q: &DVector<T>) -> Result<SE3<T>, DynamicsError> {
    if q.len() < 7 {
        return Err(DynamicsError::Dimension {
            what: "q",
            expected: 7,
            got: q.len(),
        });
    }
    placement_of(q.as_slice())
}

/// `world_M_base` from the first 7 entries of a slice (len ≥ 7, checked by the callers).
#[inline]
pub(crate) fn placement_of<T: Scalar>(q: &[T]) -> Result<SE3<T>, DynamicsError> {
    let quat = Vector4::new(q[3], q[4], q[5], q[6]);
    if quat.norm_squared() < cst::<T>(1e-12) {
        return Err(DynamicsError::ZeroQuaternion);
    }
    Ok(SE3::new(
        so3::quaternion_to_matrix(&quat),
        Vector3::new(q[0], q[1], q[2]),
    ))
}

/// Rotation by `angle` about the unit `axis` (Rodrigues), with exact fast paths for x, y, z.
#[inline(always)]
pub fn axis_rotation<T: Scalar>(axis: &Vector3<T>, angle: T) -> Matrix3<T> {
    let (s, c) = angle.sin_cos();
    let (z, o) = (T::zero(), T::one());
    if axis.y == z && axis.z == z && axis.x == o {
        return Matrix3::new(o, z, z, z, c, -s, z, s, c);
    }
    if axis.x == z && axis.z == z && axis.y == o {
        return Matrix3::new(c, z, s, z, o, z, -s, z, c);
    }
    if axis.x == z && axis.y == z && axis.z == o {
        return Matrix3::new(c, -s, z, s, c, z, z, z, o);
    }
    Matrix3::identity() * c + skew(axis) * s + axis * axis.transpose() * (o - c)
}

/// `r · Rot(axis, angle)`; for the coordinate axes only two columns change (12 products, not 27).
#[inline(always)]
pub fn mul_axis_rotation<T: Scalar>(r: &Matrix3<T>, axis: &Vector3<T>, angle: T) -> Matrix3<T> {
    let (z, o) = (T::zero(), T::one());
    let (s, c) = angle.sin_cos();
    let (c0, c1, c2) = (
        r.column(0).into_owned(),
        r.column(1).into_owned(),
        r.column(2).into_owned(),
    );
    if axis.y == z && axis.z == z && axis.x == o {
        return Matrix3::from_columns(&[c0, c1 * c + c2 * s, c2 * c - c1 * s]);
    }
    if axis.x == z && axis.z == z && axis.y == o {
        return Matrix3::from_columns(&[c0 * c - c2 * s, c1, c0 * s + c2 * c]);
    }
    if axis.x == z && axis.y == z && axis.z == o {
        return Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2]);
    }
    r * axis_rotation(axis, angle)
}

/// `parent_M_body` of body `k ≥ 1` at joint angle `angle`.
#[inline(always)]
pub(crate) fn joint_local_placement<T: Scalar>(model: &Model<T>, k: usize, angle: T) -> SE3<T> {
    let jp = &model.joint_placement[k];
    SE3::new(
        mul_axis_rotation(&jp.rotation, &model.joint_axis[k], angle),
        jp.translation,
    )
}

/// The neutral configuration: base at the origin, identity orientation, zero joint angles.
pub fn neutral<T: Scalar>(model: &Model<T>) -> DVector<T> {
    let mut q = DVector::zeros(model.nq);
    q[6] = T::one();
    q
}

/// Writes `q ⊕ v` into `out` (all lengths checked: q and out nq, v nv).
pub fn integrate<T: Scalar>(
    model: &Model<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    out: &mut DVector<T>,
) -> Result<(), DynamicsError> {
    check_q(model, q)?;
    check_v(model, "v", v)?;
    check_len("out", model.nq, out.len())?;
    integrate_slices(q.as_slice(), v.as_slice(), out.as_mut_slice())
}

/// `q ⊕ v` on plain slices (q and out of one length nq ≥ 7, v of nq − 1; the caller checks):
/// the one implementation behind [`integrate`] and the fixed-size [`crate::chart`].
pub(crate) fn integrate_slices<T: Scalar>(q: &[T], v: &[T], out: &mut [T]) -> Result<(), DynamicsError> {
    let quat = Vector4::new(q[3], q[4], q[5], q[6]);
    let n = quat.norm();
    if n < cst::<T>(1e-6) {
        return Err(DynamicsError::ZeroQuaternion);
    }
    let quat = quat / n;
    let m0 = SE3::new(
        so3::quaternion_to_matrix(&quat),
        Vector3::new(q[0], q[1], q[2]),
    );
    let xi = Motion::new(
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    );
    let step = exp6(&xi);
    let p = m0.act_point(&step.translation);
    let mut q1 = so3::quaternion_mul(&quat, &so3::quaternion_exp(&xi.angular));
    q1 /= q1.norm();
    for i in 0..3 {
        out[i] = p[i];
    }
    for i in 0..4 {
        out[3 + i] = q1[i];
    }
    for i in 7..q.len() {
        out[i] = q[i] + v[i - 1];
    }
    Ok(())
}

/// Writes `q1 ⊖ q0` (the tangent vector taking q0 to q1 in unit time) into `out` (len nv).
pub fn difference<T: Scalar>(
    model: &Model<T>,
    q0: &DVector<T>,
    q1: &DVector<T>,
    out: &mut DVector<T>,
) -> Result<(), DynamicsError> {
    check_q(model, q0)?;
    check_q(model, q1)?;
    check_len("out", model.nv, out.len())?;
    difference_slices(q0.as_slice(), q1.as_slice(), out.as_mut_slice())
}

/// `q1 ⊖ q0` on plain slices (q0, q1 of one length nq ≥ 7, out of nq − 1; the caller checks).
pub(crate) fn difference_slices<T: Scalar>(q0: &[T], q1: &[T], out: &mut [T]) -> Result<(), DynamicsError> {
    let m0 = placement_of(q0)?;
    let m1 = placement_of(q1)?;
    let xi = log6(&(m0.inverse() * m1));
    for i in 0..3 {
        out[i] = xi.linear[i];
        out[3 + i] = xi.angular[i];
    }
    for i in 6..out.len() {
        out[i] = q1[i + 1] - q0[i + 1];
    }
    Ok(())
}

/// Normalises the base quaternion of `q` in place (after an external integrator).
pub fn normalize<T: Scalar>(model: &Model<T>, q: &mut DVector<T>) -> Result<(), DynamicsError> {
    check_q(model, q)?;
    let n = base_quaternion(q).norm();
    if n < cst::<T>(1e-6) {
        return Err(DynamicsError::ZeroQuaternion);
    }
    for i in 3..7 {
        q[i] /= n;
    }
    Ok(())
}
