//! Rigid transforms (elements of SE(3)) and their action on spatial quantities.

use super::{Force, Inertia, Motion};
use crate::scalar::Scalar;
use nalgebra::{Matrix3, Matrix6, Vector3};
use std::ops::Mul;

/// A rigid transform `a_M_b`: the pose of frame `b` in frame `a` (rotation `a_R_b`, translation =
/// origin of `b` in `a`). `act` maps quantities expressed in `b` into `a`; `act_inv` the reverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SE3<T: Scalar> {
    /// Rotation `a_R_b` (columns are `b`'s axes in `a`).
    pub rotation: Matrix3<T>,
    /// Origin of `b` expressed in `a`, m.
    pub translation: Vector3<T>,
}

impl<T: Scalar> SE3<T> {
    /// A transform from rotation and translation.
    #[inline(always)]
    pub fn new(rotation: Matrix3<T>, translation: Vector3<T>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// The identity.
    #[inline(always)]
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The inverse `b_M_a`.
    #[inline(always)]
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// A point expressed in `b`, mapped to `a`.
    #[inline(always)]
    pub fn act_point(&self, p: &Vector3<T>) -> Vector3<T> {
        self.rotation * p + self.translation
    }

    /// A point expressed in `a`, mapped to `b`.
    #[inline(always)]
    pub fn act_inv_point(&self, p: &Vector3<T>) -> Vector3<T> {
        self.rotation.tr_mul(&(p - self.translation))
    }

    /// A motion expressed in `b`, mapped to `a`.
    #[inline(always)]
    pub fn act_motion(&self, m: &Motion<T>) -> Motion<T> {
        let angular = self.rotation * m.angular;
        let linear = self.rotation * m.linear + self.translation.cross(&angular);
        Motion { linear, angular }
    }

    /// A motion expressed in `a`, mapped to `b`.
    #[inline(always)]
    pub fn act_inv_motion(&self, m: &Motion<T>) -> Motion<T> {
        Motion {
            linear: self
                .rotation
                .tr_mul(&(m.linear - self.translation.cross(&m.angular))),
            angular: self.rotation.tr_mul(&m.angular),
        }
    }

    /// A force expressed in `b`, mapped to `a`.
    #[inline(always)]
    pub fn act_force(&self, f: &Force<T>) -> Force<T> {
        let linear = self.rotation * f.linear;
        let angular = self.rotation * f.angular + self.translation.cross(&linear);
        Force { linear, angular }
    }

    /// A force expressed in `a`, mapped to `b`.
    #[inline(always)]
    pub fn act_inv_force(&self, f: &Force<T>) -> Force<T> {
        Force {
            linear: self.rotation.tr_mul(&f.linear),
            angular: self
                .rotation
                .tr_mul(&(f.angular - self.translation.cross(&f.linear))),
        }
    }

    /// An inertia expressed in `b`, mapped to `a`.
    #[inline(always)]
    pub fn act_inertia(&self, y: &Inertia<T>) -> Inertia<T> {
        Inertia {
            mass: y.mass,
            com: self.act_point(&y.com),
            rotational: self.rotation * y.rotational * self.rotation.transpose(),
        }
    }

    /// A symmetric 6×6 force-side operator (articulated inertia) expressed in `b`, mapped to `a`:
    /// `X* I Xᵀ*` with `X*` the force transform, computed block-wise.
    #[inline(always)]
    pub fn act_symmetric6(&self, i: &Matrix6<T>) -> Matrix6<T> {
        let r = &self.rotation;
        let p = &self.translation;
        let a = r * i.fixed_view::<3, 3>(0, 0) * r.transpose();
        let b = r * i.fixed_view::<3, 3>(0, 3) * r.transpose();
        let c = r * i.fixed_view::<3, 3>(3, 3) * r.transpose();
        // With P = [p]×: B' = B − A P, C' = C + P B' − Bᵀ P. Columns of P·X are p × X's columns,
        // rows of X·P are (−P·Xᵀ)ᵀ.
        let cross_cols = |m: &Matrix3<T>| -> Matrix3<T> {
            let c0: Vector3<T> = m.column(0).into();
            let c1: Vector3<T> = m.column(1).into();
            let c2: Vector3<T> = m.column(2).into();
            Matrix3::from_columns(&[p.cross(&c0), p.cross(&c1), p.cross(&c2)])
        };
        let ap = -cross_cols(&a.transpose()).transpose(); // A P
        let b2 = b - ap;
        let btp = -cross_cols(&b).transpose(); // Bᵀ P = −(P B)ᵀ ... (P B)ᵀ = Bᵀ Pᵀ = −Bᵀ P
        let c2 = c + cross_cols(&b2) - btp;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b2.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c2);
        out
    }

    /// The 6×6 motion transform matrix `X` (maps (linear, angular) motions from `b` to `a`).
    pub fn motion_matrix(&self) -> Matrix6<T> {
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        out.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(super::skew(&self.translation) * self.rotation));
        out
    }
}

impl SE3<f64> {
    /// Converts the scalar type (e.g. `f64` → a dual number).
    pub fn cast<U: Scalar>(&self) -> SE3<U> {
        SE3 {
            rotation: self.rotation.cast(),
            translation: self.translation.cast(),
        }
    }
}

impl<T: Scalar> Mul for SE3<T> {
    type Output = SE3<T>;
    /// Composition `a_M_b * b_M_c = a_M_c`.
    #[inline(always)]
    fn mul(self, o: SE3<T>) -> SE3<T> {
        SE3 {
            rotation: self.rotation * o.rotation,
            translation: self.rotation * o.translation + self.translation,
        }
    }
}
