//! Spatial force vectors (wrenches, momenta).

use crate::scalar::Scalar;
use nalgebra::{Vector3, Vector6};
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A spatial force: the force and the torque about the frame origin, both expressed in the same
/// frame (Pinocchio's `Force`). Also used for spatial momenta.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Force<T: Scalar> {
    /// Linear part (force), N (or momentum, kg·m/s).
    pub linear: Vector3<T>,
    /// Angular part (torque about the frame origin), N·m (or angular momentum).
    pub angular: Vector3<T>,
}

impl<T: Scalar> Force<T> {
    /// A force from its linear and angular parts.
    #[inline(always)]
    pub fn new(linear: Vector3<T>, angular: Vector3<T>) -> Self {
        Self { linear, angular }
    }

    /// The zero force.
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
        }
    }

    /// From a 6-vector ordered (linear, angular).
    #[inline(always)]
    pub fn from_vector(v: &Vector6<T>) -> Self {
        Self {
            linear: v.fixed_rows::<3>(0).into(),
            angular: v.fixed_rows::<3>(3).into(),
        }
    }

    /// As a 6-vector ordered (linear, angular).
    #[inline(always)]
    pub fn to_vector(&self) -> Vector6<T> {
        Vector6::new(
            self.linear.x,
            self.linear.y,
            self.linear.z,
            self.angular.x,
            self.angular.y,
            self.angular.z,
        )
    }
}

impl<T: Scalar> Add for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

impl<T: Scalar> AddAssign for Force<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

impl<T: Scalar> Sub for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}

impl<T: Scalar> SubAssign for Force<T> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        self.linear -= o.linear;
        self.angular -= o.angular;
    }
}

impl<T: Scalar> Neg for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            linear: -self.linear,
            angular: -self.angular,
        }
    }
}

impl<T: Scalar> Mul<T> for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: T) -> Self {
        Self {
            linear: self.linear * s,
            angular: self.angular * s,
        }
    }
}
