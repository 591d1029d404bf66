//! Spatial motion vectors (twists, spatial accelerations).

use super::Force;
use crate::scalar::Scalar;
use nalgebra::{Vector3, Vector6};
use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A spatial motion vector: the linear velocity of the frame origin and the angular velocity,
/// both expressed in the same frame (Pinocchio's `Motion`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion<T: Scalar> {
    /// Linear part (velocity of the frame origin), m/s (or m/s² for accelerations).
    pub linear: Vector3<T>,
    /// Angular part, rad/s (or rad/s²).
    pub angular: Vector3<T>,
}

impl<T: Scalar> Motion<T> {
    /// A motion from its linear and angular parts.
    #[inline(always)]
    pub fn new(linear: Vector3<T>, angular: Vector3<T>) -> Self {
        Self { linear, angular }
    }

    /// The zero motion.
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

    /// The motion cross product `self × m` (the derivative of `m` in a frame moving with `self`).
    #[inline(always)]
    pub fn cross(&self, m: &Motion<T>) -> Motion<T> {
        Motion {
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
            angular: self.angular.cross(&m.angular),
        }
    }

    /// The dual cross product `self ×* f`, acting on a force.
    #[inline(always)]
    pub fn cross_force(&self, f: &Force<T>) -> Force<T> {
        Force {
            linear: self.angular.cross(&f.linear),
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
        }
    }

    /// The power pairing `self · f` (linear·force + angular·torque).
    #[inline(always)]
    pub fn dot(&self, f: &Force<T>) -> T {
        self.linear.dot(&f.linear) + self.angular.dot(&f.angular)
    }
}

impl<T: Scalar> Add for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            linear: self.linear + o.linear,
            angular: self.angular + o.angular,
        }
    }
}

impl<T: Scalar> AddAssign for Motion<T> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.linear += o.linear;
        self.angular += o.angular;
    }
}

impl<T: Scalar> Sub for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            linear: self.linear - o.linear,
            angular: self.angular - o.angular,
        }
    }
}

impl<T: Scalar> Neg for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            linear: -self.linear,
            angular: -self.angular,
        }
    }
}

impl<T: Scalar> Mul<T> for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: T) -> Self {
        Self {
            linear: self.linear * s,
            angular: self.angular * s,
        }
    }
}
