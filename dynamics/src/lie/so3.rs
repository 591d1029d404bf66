//! SO(3): exponential, logarithm and right Jacobians; quaternion conversions.
//!
//! Quaternions are stored `[x, y, z, w]` (Pinocchio's `q[3..7]` layout).

use crate::scalar::{cst, Scalar};
use crate::spatial::skew;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Below this θ² the closed forms switch to Taylor series.
const SMALL: f64 = 1e-8;

/// `(sin θ / θ, (1 − cos θ)/θ², (θ − sin θ)/θ³)` for `θ² = t`, Taylor-expanded near 0.
#[inline(always)]
fn coefficients<T: Scalar>(theta2: T) -> (T, T, T, T, T) {
    if theta2 < cst::<T>(SMALL) {
        let a = T::one() - theta2 / cst::<T>(6.0);
        let b = cst::<T>(0.5) - theta2 / cst::<T>(24.0);
        let c = cst::<T>(1.0 / 6.0) - theta2 / cst::<T>(120.0);
        (a, b, c, T::one() - theta2 * cst::<T>(0.5), theta2.sqrt())
    } else {
        let theta = theta2.sqrt();
        let (s, co) = theta.sin_cos();
        (
            s / theta,
            (T::one() - co) / theta2,
            (theta - s) / (theta2 * theta),
            co,
            theta,
        )
    }
}

/// Rotation matrix `exp([w]×)` of a rotation vector `w` (axis × angle, rad).
#[inline]
pub fn exp3<T: Scalar>(w: &Vector3<T>) -> Matrix3<T> {
    let (a, b, _, _, _) = coefficients(w.norm_squared());
    let k = skew(w);
    Matrix3::identity() + k * a + k * k * b
}

/// Rotation vector of a rotation matrix, angle in [0, π]; robust near 0 and π (via the quaternion).
pub fn log3<T: Scalar>(r: &Matrix3<T>) -> Vector3<T> {
    let q = quaternion_from_matrix(r);
    quaternion_log(&q)
}

/// Rotation vector of a unit quaternion `[x, y, z, w]`.
pub fn quaternion_log<T: Scalar>(q: &Vector4<T>) -> Vector3<T> {
    let (mut v, mut w) = (Vector3::new(q.x, q.y, q.z), q.w);
    if w < T::zero() {
        v = -v;
        w = -w;
    }
    let n2 = v.norm_squared();
    if n2 < cst::<T>(SMALL) {
        // θ/n = 2 atan(n/w)/n ≈ (2/w)(1 − n²/(3w²)).
        v * (cst::<T>(2.0) / w * (T::one() - n2 / (cst::<T>(3.0) * w * w)))
    } else {
        let n = n2.sqrt();
        v * (cst::<T>(2.0) * n.atan2(w) / n)
    }
}

/// Unit quaternion `[x, y, z, w]` of a rotation vector.
pub fn quaternion_exp<T: Scalar>(w: &Vector3<T>) -> Vector4<T> {
    let t2 = w.norm_squared();
    let (s, c) = if t2 < cst::<T>(SMALL) {
        (
            cst::<T>(0.5) - t2 / cst::<T>(48.0),
            T::one() - t2 / cst::<T>(8.0),
        )
    } else {
        let t = t2.sqrt();
        let (s, c) = (t * cst::<T>(0.5)).sin_cos();
        (s / t, c)
    };
    Vector4::new(w.x * s, w.y * s, w.z * s, c)
}

/// Hamilton product of quaternions stored `[x, y, z, w]`.
#[inline]
pub fn quaternion_mul<T: Scalar>(a: &Vector4<T>, b: &Vector4<T>) -> Vector4<T> {
    Vector4::new(
        a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
        a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
        a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
    )
}

/// Rotation matrix of a quaternion `[x, y, z, w]`; the quaternion is normalised first.
#[inline]
pub fn quaternion_to_matrix<T: Scalar>(q: &Vector4<T>) -> Matrix3<T> {
    let n2 = q.norm_squared();
    let s = cst::<T>(2.0) / n2;
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    let (xx, yy, zz) = (x * x * s, y * y * s, z * z * s);
    let (xy, xz, yz) = (x * y * s, x * z * s, y * z * s);
    let (wx, wy, wz) = (w * x * s, w * y * s, w * z * s);
    let one = T::one();
    Matrix3::new(
        one - yy - zz,
        xy - wz,
        xz + wy,
        xy + wz,
        one - xx - zz,
        yz - wx,
        xz - wy,
        yz + wx,
        one - xx - yy,
    )
}

/// Unit quaternion `[x, y, z, w]` (with w ≥ 0) of a rotation matrix (Shepperd's method).
pub fn quaternion_from_matrix<T: Scalar>(r: &Matrix3<T>) -> Vector4<T> {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let one = T::one();
    let q = if tr > T::zero() {
        let s = (tr + one).sqrt() * cst::<T>(2.0);
        Vector4::new(
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
            s * cst::<T>(0.25),
        )
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = (one + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * cst::<T>(2.0);
        Vector4::new(
            s * cst::<T>(0.25),
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(2, 1)] - r[(1, 2)]) / s,
        )
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = (one + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * cst::<T>(2.0);
        Vector4::new(
            (r[(0, 1)] + r[(1, 0)]) / s,
            s * cst::<T>(0.25),
            (r[(1, 2)] + r[(2, 1)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
        )
    } else {
        let s = (one + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * cst::<T>(2.0);
        Vector4::new(
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            s * cst::<T>(0.25),
            (r[(1, 0)] - r[(0, 1)]) / s,
        )
    };
    let q = q / q.norm();
    if q.w < T::zero() {
        -q
    } else {
        q
    }
}

/// Right Jacobian of `exp3`: `exp(w + δ) ≈ exp(w) exp(Jr(w) δ)`;
/// `Jr = I − (1 − cos θ)/θ² [w]× + (θ − sin θ)/θ³ [w]×²`.
pub fn jexp3<T: Scalar>(w: &Vector3<T>) -> Matrix3<T> {
    let (_, b, c, _, _) = coefficients(w.norm_squared());
    let k = skew(w);
    Matrix3::identity() - k * b + k * k * c
}

/// Inverse of [`jexp3`] (the Jacobian of `log3` at `exp3(w)`, right-trivialised):
/// `I + ½[w]× + (1/θ² − (1 + cos θ)/(2θ sin θ)) [w]×²`. Valid for θ < π.
pub fn jlog3<T: Scalar>(w: &Vector3<T>) -> Matrix3<T> {
    let t2 = w.norm_squared();
    let k = skew(w);
    let d = if t2 < cst::<T>(SMALL) {
        cst::<T>(1.0 / 12.0) + t2 / cst::<T>(720.0)
    } else {
        let t = t2.sqrt();
        let (s, c) = t.sin_cos();
        T::one() / t2 - (T::one() + c) / (cst::<T>(2.0) * t * s)
    };
    Matrix3::identity() + k * cst::<T>(0.5) + k * k * d
}
