//! The simulated robot's state: everything a step reads besides the command and the parameters.
//!
//! Besides (q, v) the state carries the contact mask and the contact impulses of the previous
//! step (the contact solver's warm start), so that the simulator itself holds only scratch
//! memory (rapier's pipeline pattern) and a rollout from a copied state reproduces the live
//! simulation bit for bit.

use nalgebra::{DVector, Vector3};
use robot::{NQ, NUM_LEGS, NV};

use crate::contact::body::NUM_BODY_POINTS;

/// State of the simulated A1 (Pinocchio layout, see the `dynamics` crate docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SimState {
    /// Configuration [p (world), quaternion (x, y, z, w), 12 joints in model order], len 19.
    pub q: DVector<f64>,
    /// Velocity [base linear (base frame), base angular (base frame), 12 joint rates], len 18.
    pub v: DVector<f64>,
    /// Steps taken since the start (time = tick · dt).
    pub tick: u64,
    /// Feet in contact after the last step (bit i = SDK leg i).
    pub contact_mask: u8,
    /// Contact impulse on each foot in the last step, world frame, N·s (the solver's warm start).
    pub impulse: [Vector3<f64>; NUM_LEGS],
    /// Contact impulse on each body point ([`crate::contact::body`]) in the last step, world
    /// frame, N·s (their warm start: a robot lying on its trunk rests without creep, as on its feet).
    pub body_impulse: [Vector3<f64>; NUM_BODY_POINTS],
}

impl SimState {
    /// A state at configuration `q` (len 19) at rest, nothing in contact yet.
    pub fn at_rest(q: DVector<f64>) -> Self {
        Self { q, v: DVector::zeros(NV), tick: 0, contact_mask: 0, impulse: [Vector3::zeros(); NUM_LEGS], body_impulse: [Vector3::zeros(); NUM_BODY_POINTS] }
    }

    /// Whether q and v have the A1's sizes and every entry is finite.
    pub fn is_valid(&self) -> bool {
        self.q.len() == NQ && self.v.len() == NV && self.q.iter().chain(self.v.iter()).all(|x| x.is_finite())
    }

    /// Base orientation as a rotation (world_R_base).
    pub fn base_rotation(&self) -> nalgebra::UnitQuaternion<f64> {
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(self.q[6], self.q[3], self.q[4], self.q[5]))
    }

    /// Base linear velocity in the world frame, m/s.
    pub fn base_velocity_world(&self) -> Vector3<f64> {
        self.base_rotation() * Vector3::new(self.v[0], self.v[1], self.v[2])
    }

    /// Base position in the world, m.
    pub fn base_position(&self) -> Vector3<f64> {
        Vector3::new(self.q[0], self.q[1], self.q[2])
    }

    /// Joint angles in SDK motor order, rad.
    pub fn joint_positions(&self, map: &dynamics::MotorMap) -> [f64; robot::NUM_MOTORS] {
        std::array::from_fn(|i| self.q[map.q_index(i)])
    }

    /// Joint rates in SDK motor order, rad/s.
    pub fn joint_velocities(&self, map: &dynamics::MotorMap) -> [f64; robot::NUM_MOTORS] {
        std::array::from_fn(|i| self.v[map.v_index(i)])
    }

    /// Copies `other` into `self` without allocating (sizes must match).
    pub fn copy_from(&mut self, other: &SimState) {
        self.q.copy_from(&other.q);
        self.v.copy_from(&other.v);
        self.tick = other.tick;
        self.contact_mask = other.contact_mask;
        self.impulse = other.impulse;
        self.body_impulse = other.body_impulse;
    }
}
