//! Composite Rigid Body Algorithm: the joint-space inertia matrix M(q).
//!
//! Backward pass over the bodies: the composite inertia `Ic_k` of each subtree (body frame)
//! gives column k as `F = Ic_k S_k`, carried up the chain of ancestors (one force transform per
//! step) and dotted with their axes; the base block is `Ic_0` itself.

use crate::configuration::{base_placement, check_q, joint_local_placement};
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{skew, Force, Inertia, SE3};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The mass matrix at `q` (len nq).
///
/// Returns `data.crba.mass_matrix` (nv × nv, symmetric, both triangles filled, armature on the
/// joint diagonal). Also fills `data.crba.composite` (subtree inertias in origin form, body
/// frames; `composite[0]` is the whole robot in the base frame) and `data.kinematics.local`.
pub fn crba<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
) -> Result<&'d DMatrix<T>, DynamicsError> {
    data.check(model)?;
    check_q(model, q)?;
    let kin = &mut data.kinematics;
    let ws = &mut data.crba;
    kin.local[0] = base_placement(q)?;
    ws.composite[0] = CompositeInertia::from_inertia(&model.body_inertia[0]);
    for k in 1..model.nbodies() {
        kin.local[k] = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
        ws.composite[k] = CompositeInertia::from_inertia(&model.body_inertia[k]);
    }
    let m = &mut ws.mass_matrix;
    for k in (1..model.nbodies()).rev() {
        let ik = Model::<T>::v_index(k);
        let axis = model.joint_axis[k];
        let yk = ws.composite[k];
        // F = Ic S with S = (0, axis): (axis × h, I_o axis).
        let mut f = Force::new(axis.cross(&yk.first_moment), yk.rotational * axis);
        m[(ik, ik)] = axis.dot(&f.angular) + model.armature[ik];
        let mut j = k;
        loop {
            f = kin.local[j].act_force(&f);
            j = model.parent[j];
            if j == 0 {
                break;
            }
            let ij = Model::<T>::v_index(j);
            let x = model.joint_axis[j].dot(&f.angular);
            m[(ij, ik)] = x;
            m[(ik, ij)] = x;
        }
        for r in 0..3 {
            m[(r, ik)] = f.linear[r];
            m[(ik, r)] = f.linear[r];
            m[(3 + r, ik)] = f.angular[r];
            m[(ik, 3 + r)] = f.angular[r];
        }
        let p = model.parent[k];
        let moved = yk.transformed(&kin.local[k]);
        ws.composite[p].add(&moved);
    }
    let y0 = ws.composite[0];
    let hx = skew(&y0.first_moment);
    for r in 0..3 {
        for c in 0..3 {
            m[(r, c)] = if r == c { y0.mass } else { T::zero() };
            m[(r, 3 + c)] = -hx[(r, c)];
            m[(3 + r, c)] = hx[(r, c)];
            m[(3 + r, 3 + c)] = y0.rotational[(r, c)];
        }
    }
    Ok(&ws.mass_matrix)
}

/// A subtree's spatial inertia in "origin form": mass, first moment `h = m c` and rotational
/// inertia about the frame origin. Sums are plain additions and frame changes need no division,
/// which is why CRBA accumulates composites this way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompositeInertia<T: Scalar> {
    /// Mass, kg.
    pub mass: T,
    /// First moment of mass `m c` about the frame origin, kg·m.
    pub first_moment: Vector3<T>,
    /// Rotational inertia about the frame origin, kg·m².
    pub rotational: Matrix3<T>,
}

impl<T: Scalar> CompositeInertia<T> {
    /// Nothing.
    pub fn zero() -> Self {
        Self {
            mass: T::zero(),
            first_moment: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }

    /// From the COM form.
    #[inline(always)]
    pub fn from_inertia(y: &Inertia<T>) -> Self {
        Self {
            mass: y.mass,
            first_moment: y.com * y.mass,
            rotational: y.rotational_about_origin(),
        }
    }

    /// To the COM form (zero mass gives the zero inertia).
    pub fn to_inertia(&self) -> Inertia<T> {
        if self.mass <= T::zero() {
            return Inertia::zero();
        }
        let c = self.first_moment / self.mass;
        let cx = skew(&c);
        Inertia::new(self.mass, c, self.rotational + cx * cx * self.mass)
    }

    /// Adds a body expressed in the same frame.
    #[inline(always)]
    pub fn add(&mut self, o: &Self) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational += o.rotational;
    }

    /// Expressed in frame `a` given `a_M_b` (self in `b`):
    /// `h' = R h + m p`, `I' = R I Rᵀ − (p h''ᵀ + h'' pᵀ) + 2 (h''·p) 1 − m (p pᵀ − |p|² 1)` with `h'' = R h`.
    #[inline(always)]
    pub fn transformed(&self, a_m_b: &SE3<T>) -> Self {
        let r = &a_m_b.rotation;
        let p = &a_m_b.translation;
        let rh = r * self.first_moment;
        let mut i = r * self.rotational * r.transpose();
        let two_hp = (rh.dot(p) + rh.dot(p)) + self.mass * p.norm_squared();
        i -= p * rh.transpose() + rh * p.transpose() + p * p.transpose() * self.mass;
        i[(0, 0)] += two_hp;
        i[(1, 1)] += two_hp;
        i[(2, 2)] += two_hp;
        Self {
            mass: self.mass,
            first_moment: rh + p * self.mass,
            rotational: i,
        }
    }
}
