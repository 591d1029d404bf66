//! Rigid-body spatial inertia: mass, centre of mass and rotational inertia about it.

use super::{skew, Force, Motion};
use crate::scalar::Scalar;
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::ops::{Add, AddAssign};

/// The spatial inertia of a rigid body in some frame (Pinocchio's `Inertia`): 10 parameters, not a
/// 6×6 matrix, so that sums and frame changes stay cheap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia<T: Scalar> {
    /// Mass, kg.
    pub mass: T,
    /// Centre of mass in the frame, m.
    pub com: Vector3<T>,
    /// Rotational inertia about the centre of mass, axes of the frame, kg·m² (symmetric).
    pub rotational: Matrix3<T>,
}

impl<T: Scalar> Inertia<T> {
    /// An inertia from mass, centre of mass and the rotational inertia about the centre of mass.
    pub fn new(mass: T, com: Vector3<T>, rotational: Matrix3<T>) -> Self {
        Self {
            mass,
            com,
            rotational,
        }
    }

    /// The inertia of nothing (zero mass).
    pub fn zero() -> Self {
        Self {
            mass: T::zero(),
            com: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }

    /// The momentum `I·v` of a body moving with twist `v` (both in this frame).
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion<T>) -> Force<T> {
        let linear = (v.linear - self.com.cross(&v.angular)) * self.mass;
        let angular = self.rotational * v.angular + self.com.cross(&linear);
        Force { linear, angular }
    }

    /// The rotational inertia about the frame origin, `I_c − m [c]×²`.
    pub fn rotational_about_origin(&self) -> Matrix3<T> {
        let c = skew(&self.com);
        self.rotational - c * c * self.mass
    }

    /// The 6×6 matrix in (linear, angular) order: `[[m I, −m[c]×], [m[c]×, I_c − m[c]×²]]`.
    pub fn to_matrix(&self) -> Matrix6<T> {
        let c = skew(&self.com) * self.mass;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-c));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&c);
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.rotational_about_origin());
        out
    }

    /// Kinetic energy `½ vᵀ I v` of a body moving with twist `v`.
    pub fn kinetic_energy(&self, v: &Motion<T>) -> T {
        v.dot(&self.mul_motion(v)) * crate::scalar::cst(0.5)
    }
}

impl<T: Scalar> Add for Inertia<T> {
    type Output = Self;
    /// The inertia of two bodies rigidly joined (both expressed in the same frame).
    fn add(self, o: Self) -> Self {
        let mass = self.mass + o.mass;
        if mass <= T::zero() {
            return Self::zero();
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        // Parallel axis: shift each rotational inertia from its own COM to the common one.
        let d1 = skew(&(self.com - com));
        let d2 = skew(&(o.com - com));
        let rotational = self.rotational + o.rotational - d1 * d1 * self.mass - d2 * d2 * o.mass;
        Self {
            mass,
            com,
            rotational,
        }
    }
}

impl<T: Scalar> AddAssign for Inertia<T> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
