//! Spatial algebra in Pinocchio's conventions.
//!
//! Three distinct types keep twists, wrenches and inertias apart (adding a [`Motion`] to a
//! [`Force`] does not compile), and [`SE3`] moves them between frames. Six-vectors are ordered
//! (linear, angular) as in Pinocchio. Frame notation: `a_M_b` (an [`SE3`]) maps coordinates in
//! frame `b` to frame `a`; `act` goes b → a, `act_inv` goes a → b.

mod force;
mod inertia;
mod motion;
mod transform;

pub use force::Force;
pub use inertia::Inertia;
pub use motion::Motion;
pub use transform::SE3;

use crate::scalar::Scalar;
use nalgebra::{Matrix3, Vector3};

/// The skew-symmetric matrix `[w]×` with `[w]× x = w × x`.
#[inline(always)]
pub fn skew<T: Scalar>(w: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -w.z, w.y, w.z, z, -w.x, -w.y, w.x, z)
}

/// The vector `w` of a skew-symmetric matrix `[w]×` (its antisymmetric part if not exactly skew).
#[inline(always)]
pub fn unskew<T: Scalar>(m: &Matrix3<T>) -> Vector3<T> {
    let h = crate::scalar::cst::<T>(0.5);
    Vector3::new(
        (m[(2, 1)] - m[(1, 2)]) * h,
        (m[(0, 2)] - m[(2, 0)]) * h,
        (m[(1, 0)] - m[(0, 1)]) * h,
    )
}
