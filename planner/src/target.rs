//! The stand target (used until a walking reference exists, and for the motor-block case the
//! paper's HiLQR "replans a stand", VI-C): the stand pose with its feet on the ground, at
//! rest, the joint torques that hold it on four feet, and those feet's forces.

use crate::system::{Torques, A1};
use dynamics::chart::State;
use dynamics::{stand_configuration, stand_torques, Data, DynamicsError, StanceSet};
use hilqr::mpc::{HybridReference, ReferenceError};
use hilqr::{IntegratorSettings, Trajectory};
use robot::{NQ, NUM_LEGS, NUM_MOTORS};

/// The standing robot: state, holding torques and the four feet's forces (world, N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stand {
    /// Stand pose (`robot::STAND_POSE`), feet on the ground, at rest.
    pub x: State,
    /// Joint torques that hold it on four feet (model order).
    pub u: Torques,
    /// Contact force per SDK leg (3 each), world frame.
    pub grf: [f64; 3 * NUM_LEGS],
}

impl Stand {
    /// The stand of `a1` in pose `joints` (SDK order).
    pub fn new(a1: &A1, joints: &[f64; NUM_MOTORS]) -> Result<Self, DynamicsError> {
        let model = a1.model();
        let mut data = Data::new(model);
        let q = stand_configuration(model, &mut data, a1.motor_map(), joints)?;
        let tau = stand_torques(model, &mut data, &q, StanceSet::ALL4)?.clone();
        let mut x = State::zeros();
        x.as_mut_slice()[..NQ].copy_from_slice(q.as_slice());
        let u = Torques::from_fn(|j, _| tau[6 + j]);
        let mut ad = hilqr::HybridSystem::create_data(a1);
        let grf = a1.contact_forces(&mut ad, StanceSet::ALL4, &x, &u)?;
        Ok(Self { x, u, grf })
    }

    /// The target of `steps` knot intervals of `dt`: the stand at every knot, four feet, no
    /// events; padded past its end with the stand torques.
    pub fn reference(&self, a1: &A1, steps: usize, dt: f64) -> Result<HybridReference<StanceSet, { robot::NX }, NUM_MOTORS>, ReferenceError> {
        let mut traj = Trajectory::new(steps, 0.0, dt, StanceSet::ALL4, 4);
        traj.xs.iter_mut().for_each(|x| *x = self.x);
        traj.us.iter_mut().for_each(|u| *u = self.u);
        HybridReference::new(a1, &IntegratorSettings::default(), traj, self.u, 4)
    }
}
