//! The scalar type the algorithms are generic over.
//!
//! Everything runs on `f64` in production; the same code runs on dual numbers (num-dual's
//! `Dual64`, which implements `RealField`) so that tests can take exact forward-mode derivatives.

use nalgebra::RealField;

/// A real scalar usable by every algorithm of the crate: `f64`, or a dual number in tests.
pub trait Scalar: RealField + Copy {}

impl<T: RealField + Copy> Scalar for T {}

/// Converts an `f64` constant into the scalar type (exact for `f64`).
#[inline(always)]
pub fn cst<T: Scalar>(x: f64) -> T {
    nalgebra::convert(x)
}
