//! The immutable rigid-body model: a floating base and a tree of revolute joints.
//!
//! Indexing key (used by every algorithm):
//! - body `0` is the floating base (the URDF root link plus every link fixed to it);
//!   bodies `k = 1..nbodies` each hang on one revolute joint, in depth-first order with siblings
//!   sorted by joint name (Pinocchio's URDF order, so q/v compare directly with Pinocchio's);
//! - `parent[k] < k`; the joint of body `k` has configuration index `7 + k − 1` and velocity
//!   index `6 + k − 1`;
//! - q = [base position (world, 3), base quaternion (x, y, z, w), joint angles];
//!   v = [base linear velocity (base frame), base angular velocity (base frame), joint rates].

mod a1;
mod collision;
mod urdf;

pub use a1::{MotorMap, A1_URDF};
pub use collision::{CollisionKind, CollisionPoint, A1_COLLISION_POINTS, A1_HIP_RADIUS, A1_KNEE_RADIUS, A1_THIGH_SHOULDER_RADIUS};
pub use urdf::ModelOptions;

use crate::scalar::Scalar;
use crate::spatial::{Inertia, SE3};
use nalgebra::{DVector, Vector3};

/// A foot: a sphere fixed to a body, touching the ground at its lowest point.
#[derive(Clone, Debug)]
pub struct Foot<T: Scalar> {
    /// Link name in the URDF.
    pub name: String,
    /// Body the foot is fixed to.
    pub body: usize,
    /// Sphere centre in the body's joint frame, m.
    pub position: Vector3<T>,
    /// Sphere radius, m (foot height = centre z − radius).
    pub radius: T,
    /// Velocity indices that move the foot (the base's 0..6 and the joints of its chain), ascending.
    pub support: Vec<usize>,
}

/// The immutable model (Pinocchio's `Model`), built once from a URDF. See the module docs for the
/// indexing key. Scratch memory lives in [`crate::Data`].
#[derive(Clone, Debug)]
pub struct Model<T: Scalar = f64> {
    /// Robot name from the URDF.
    pub name: String,
    /// Configuration dimension, `7 + njoints`.
    pub nq: usize,
    /// Velocity dimension, `6 + njoints`.
    pub nv: usize,
    /// Parent body of each body (`parent[0] = 0`, unused).
    pub parent: Vec<usize>,
    /// Pose of each joint frame in its parent body's frame at zero angle (`parent_M_joint`).
    pub joint_placement: Vec<SE3<T>>,
    /// Unit rotation axis of each joint in its own frame (entry 0 unused).
    pub joint_axis: Vec<Vector3<T>>,
    /// Inertia of each body in its joint frame (fixed links merged in).
    pub body_inertia: Vec<Inertia<T>>,
    /// Joint names of bodies `1..` (`joint_names[k − 1]` for body `k`).
    pub joint_names: Vec<String>,
    /// URDF link name of each body (`body_names[0]` is the root link).
    pub body_names: Vec<String>,
    /// Rotor armature added to the mass matrix diagonal, per velocity index (0 for the base), kg·m².
    pub armature: DVector<T>,
    /// Lower position limit per joint (model order), rad.
    pub lower_limit: Vec<f64>,
    /// Upper position limit per joint (model order), rad.
    pub upper_limit: Vec<f64>,
    /// Effort limit per joint (model order), N·m.
    pub effort_limit: Vec<f64>,
    /// Velocity limit per joint (model order), rad/s.
    pub velocity_limit: Vec<f64>,
    /// Feet, in the order given in [`ModelOptions::feet`] (SDK leg order FR, FL, RR, RL for the A1).
    pub feet: Vec<Foot<T>>,
    /// Gravity acceleration in the world frame, m/s² (default (0, 0, −9.81)).
    pub gravity: Vector3<T>,
    /// Parent of each velocity index in the tree-sparse Cholesky (`usize::MAX` for none).
    pub(crate) dof_parent: Vec<usize>,
    /// The ancestors of every velocity index in the factor's tree, nearest first (the chain that
    /// `dof_parent` links), all in one list: dof i's are `dof_ancestors[dof_ancestor_start[i]..
    /// dof_ancestor_start[i + 1]]`. The factorisation and the solves walk these slices, whose
    /// loads do not wait on each other as a walk of the parent links does.
    pub(crate) dof_ancestors: Vec<usize>,
    pub(crate) dof_ancestor_start: Vec<usize>,
}

impl<T: Scalar> Model<T> {
    /// Number of bodies including the floating base.
    #[inline(always)]
    pub fn nbodies(&self) -> usize {
        self.parent.len()
    }

    /// Number of revolute joints.
    #[inline(always)]
    pub fn njoints(&self) -> usize {
        self.parent.len() - 1
    }

    /// Number of feet.
    #[inline(always)]
    pub fn nfeet(&self) -> usize {
        self.feet.len()
    }

    /// Velocity index of body `k ≥ 1`'s joint.
    #[inline(always)]
    pub fn v_index(k: usize) -> usize {
        5 + k
    }

    /// Configuration index of body `k ≥ 1`'s joint.
    #[inline(always)]
    pub fn q_index(k: usize) -> usize {
        6 + k
    }

    /// Velocity indices that move a point fixed to `body`: the base's 0..6, then the joints of
    /// the chain from the root down to `body`, ascending (a child's index exceeds its parent's).
    pub fn support(&self, body: usize) -> Vec<usize> {
        let mut chain = vec![];
        let mut k = body;
        while k != 0 {
            chain.push(Self::v_index(k));
            k = self.parent[k];
        }
        (0..6).chain(chain.into_iter().rev()).collect()
    }

    /// Body index of the joint named `name`.
    pub fn body_of_joint(&self, name: &str) -> Option<usize> {
        self.joint_names
            .iter()
            .position(|n| n == name)
            .map(|i| i + 1)
    }

    /// The ancestors of velocity index `i` in the tree-sparse factor `M = Lᵀ D L` (the dofs `j`
    /// with `L[i][j]` possibly nonzero), nearest first. The floating base's six dofs form a
    /// chain 0 ← 1 ← … ← 5, a joint's parent dof is its parent body's joint (or dof 5).
    #[inline(always)]
    pub fn dof_ancestors(&self, i: usize) -> &[usize] {
        &self.dof_ancestors[self.dof_ancestor_start[i]..self.dof_ancestor_start[i + 1]]
    }

    /// Fills the ancestor lists from `dof_parent`.
    pub(crate) fn index_dof_ancestors(&mut self) {
        self.dof_ancestors.clear();
        self.dof_ancestor_start.clear();
        for i in 0..self.dof_parent.len() {
            self.dof_ancestor_start.push(self.dof_ancestors.len());
            let mut j = self.dof_parent[i];
            while j != usize::MAX {
                self.dof_ancestors.push(j);
                j = self.dof_parent[j];
            }
        }
        self.dof_ancestor_start.push(self.dof_ancestors.len());
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> T {
        self.body_inertia.iter().fold(T::zero(), |m, y| m + y.mass)
    }
}

impl Model<f64> {
    /// The same model on another scalar type (e.g. dual numbers for derivative tests).
    pub fn cast<U: Scalar>(&self) -> Model<U> {
        Model {
            name: self.name.clone(),
            nq: self.nq,
            nv: self.nv,
            parent: self.parent.clone(),
            joint_placement: self.joint_placement.iter().map(|m| m.cast()).collect(),
            joint_axis: self.joint_axis.iter().map(|a| a.cast()).collect(),
            body_inertia: self
                .body_inertia
                .iter()
                .map(|y| Inertia::new(nalgebra::convert(y.mass), y.com.cast(), y.rotational.cast()))
                .collect(),
            joint_names: self.joint_names.clone(),
            body_names: self.body_names.clone(),
            armature: self.armature.clone().cast(),
            lower_limit: self.lower_limit.clone(),
            upper_limit: self.upper_limit.clone(),
            effort_limit: self.effort_limit.clone(),
            velocity_limit: self.velocity_limit.clone(),
            feet: self
                .feet
                .iter()
                .map(|f| Foot {
                    name: f.name.clone(),
                    body: f.body,
                    position: f.position.cast(),
                    radius: nalgebra::convert(f.radius),
                    support: f.support.clone(),
                })
                .collect(),
            gravity: self.gravity.cast(),
            dof_parent: self.dof_parent.clone(),
            dof_ancestors: self.dof_ancestors.clone(),
            dof_ancestor_start: self.dof_ancestor_start.clone(),
        }
    }
}
