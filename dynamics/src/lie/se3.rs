//! SE(3): exponential, logarithm and right Jacobians (twists ordered (linear, angular)).

use super::so3::{exp3, jexp3, jlog3, log3};
use crate::scalar::{cst, Scalar};
use crate::spatial::{skew, Motion, SE3};
use nalgebra::{Matrix3, Matrix6, Vector3};

/// Below this θ² the coefficients of `Q` use their series (the closed forms cancel badly).
const SMALL: f64 = 1e-2;

/// `V(w) = I + (1 − cos θ)/θ² [w]× + (θ − sin θ)/θ³ [w]×²` (the left Jacobian of SO(3)).
fn left_jacobian3<T: Scalar>(w: &Vector3<T>) -> Matrix3<T> {
    jexp3(&-w)
}

/// The transform `exp(ξ)` of a twist ξ = (ρ, ω): rotation `exp3(ω)`, translation `V(ω) ρ`.
pub fn exp6<T: Scalar>(xi: &Motion<T>) -> SE3<T> {
    SE3::new(exp3(&xi.angular), left_jacobian3(&xi.angular) * xi.linear)
}

/// The twist ξ with `exp6(ξ) = m` (rotation angle in [0, π]).
pub fn log6<T: Scalar>(m: &SE3<T>) -> Motion<T> {
    let w = log3(&m.rotation);
    Motion::new(super::so3::jlog3(&-w) * m.translation, w)
}

/// Barfoot's `Q(ρ, φ)`, the off-diagonal block of the SE(3) left Jacobian in (ρ, φ) order.
fn q_block<T: Scalar>(rho: &Vector3<T>, phi: &Vector3<T>) -> Matrix3<T> {
    let t2 = phi.norm_squared();
    let (rx, px) = (skew(rho), skew(phi));
    let (c1, c2, c3) = if t2 < cst::<T>(SMALL) {
        // Series of the three coefficients below.
        (
            cst::<T>(1.0 / 6.0) - t2 / cst::<T>(120.0) + t2 * t2 / cst::<T>(5040.0),
            cst::<T>(1.0 / 24.0) - t2 / cst::<T>(720.0) + t2 * t2 / cst::<T>(40320.0),
            cst::<T>(1.0 / 120.0) - t2 / cst::<T>(2520.0) + t2 * t2 / cst::<T>(120960.0),
        )
    } else {
        let t = t2.sqrt();
        let (s, c) = t.sin_cos();
        let t3 = t2 * t;
        let t4 = t2 * t2;
        let t5 = t4 * t;
        (
            (t - s) / t3,
            (t2 * cst::<T>(0.5) + c - T::one()) / t4,
            (t * cst::<T>(2.0) - s * cst::<T>(3.0) + t * c) / (t5 * cst::<T>(2.0)),
        )
    };
    let pr = px * rx;
    let rp = rx * px;
    let prp = pr * px;
    rx * cst::<T>(0.5)
        + (pr + rp + prp) * c1
        + (px * pr + rp * px - prp * cst::<T>(3.0)) * c2
        + (prp * px + px * prp) * c3
}

/// Right Jacobian of `exp6`: `exp(ξ + δ) ≈ exp(ξ)·exp(Jr(ξ) δ)` (Pinocchio's `Jexp6`).
pub fn jexp6<T: Scalar>(xi: &Motion<T>) -> Matrix6<T> {
    let (rho, phi) = (-xi.linear, -xi.angular);
    let jr = left_jacobian3(&phi);
    let q = q_block(&rho, &phi);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&jr);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&jr);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&q);
    out
}

/// Right Jacobian of `log6` at `m` (the inverse of `jexp6(log6(m))`, Pinocchio's `Jlog6`).
pub fn jlog6<T: Scalar>(m: &SE3<T>) -> Matrix6<T> {
    let xi = log6(m);
    let (rho, phi) = (-xi.linear, -xi.angular);
    let a_inv = jlog3(&xi.angular);
    let q = q_block(&rho, &phi);
    let off = -(a_inv * q * a_inv);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a_inv);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&a_inv);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&off);
    out
}
