//! `EstimatedState` (estimator → planner, tracker) and `GroundTruth` (sim_bridge only).

use iceoryx2::prelude::ZeroCopySend;
use robot::{NUM_LEGS, NUM_MOTORS, NQ, NV};

use crate::header::Header;
use crate::validate::{check_finite, check_header, check_quaternion, check_range, ValidationError, Validate};

/// Bit in [`EstimatedState::health_flags`]: no foot is in trusted contact, so the base position
/// and velocity are dead-reckoned from the IMU (e.g. while the motors are blocked mid-air).
pub const HEALTH_DEGRADED: u32 = 1 << 0;
/// Bit in [`EstimatedState::health_flags`]: the estimator's input (`LowState`) is late; this
/// sample is a prediction only.
pub const HEALTH_STALE_INPUT: u32 = 1 << 1;
/// Bit in [`EstimatedState::health_flags`]: robot time jumped (forward by more than the
/// estimator's largest gap, or backward: a clock reset or a restarted bridge), and the filter was
/// reset at its last estimate with zero velocity; set for a short while after the reset.
pub const HEALTH_TIME_RESET: u32 = 1 << 2;
/// All defined health bits.
pub const HEALTH_ALL: u32 = HEALTH_DEGRADED | HEALTH_STALE_INPUT | HEALTH_TIME_RESET;

/// Number of entries of [`EstimatedState::covariance_diagonal`]: the linear KF's state
/// (base position 3, base velocity 3, four foot positions 12).
pub const COVARIANCE_DIM: usize = 18;

/// The floating-base state of the robot as the estimator (or the simulator) sees it.
///
/// Frames: `base_linear_velocity_world` is in the world frame; `base_angular_velocity_body` in the
/// base (trunk) frame. The solver's state vector uses the base-frame linear velocity instead:
/// [`EstimatedState::to_qv`] converts.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::EstimatedState")]
pub struct EstimatedState {
    /// Common header.
    pub header: Header,
    /// `header.seq` of the `LowState` this estimate was computed from.
    pub low_state_seq: u64,
    /// Robot time of that `LowState`, ns.
    pub robot_time_ns: u64,
    /// Base (trunk frame origin) position in the world, m.
    pub base_position: [f64; 3],
    /// Base orientation in the world as (x, y, z, w).
    pub base_orientation_xyzw: [f64; 4],
    /// Base linear velocity, world frame, m/s.
    pub base_linear_velocity_world: [f64; 3],
    /// Base angular velocity, base frame, rad/s.
    pub base_angular_velocity_body: [f64; 3],
    /// Joint positions in SDK order, rad.
    pub joint_q: [f64; NUM_MOTORS],
    /// Joint velocities in SDK order, rad/s.
    pub joint_dq: [f64; NUM_MOTORS],
    /// Foot positions in the world (contact point, i.e. sphere centre − radius along z), m, leg order FR, FL, RR, RL.
    pub foot_position_world: [[f64; 3]; NUM_LEGS],
    /// Contact probability per leg in [0, 1].
    pub contact_probability: [f64; NUM_LEGS],
    /// Diagonal of the filter's covariance (zero for ground truth).
    pub covariance_diagonal: [f64; COVARIANCE_DIM],
    /// Bit i set: leg i is in contact (`robot::Leg::mask_bit`).
    pub contact_mask: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 3],
    /// `HEALTH_*` bits.
    pub health_flags: u32,
}

impl Default for EstimatedState {
    fn default() -> Self {
        Self {
            header: Header::default(),
            low_state_seq: 0,
            robot_time_ns: 0,
            base_position: [0.0; 3],
            base_orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            base_linear_velocity_world: [0.0; 3],
            base_angular_velocity_body: [0.0; 3],
            joint_q: [0.0; NUM_MOTORS],
            joint_dq: [0.0; NUM_MOTORS],
            foot_position_world: [[0.0; 3]; NUM_LEGS],
            contact_probability: [0.0; NUM_LEGS],
            covariance_diagonal: [0.0; COVARIANCE_DIM],
            contact_mask: 0,
            _pad: [0; 3],
            health_flags: 0,
        }
    }
}

impl EstimatedState {
    /// The state in the solver's layout (see the crate docs):
    /// q = [p, quaternion (x, y, z, w), 12 joints], v = [base linear (base frame), base angular
    /// (base frame), 12 joint rates].
    pub fn to_qv(&self) -> ([f64; NQ], [f64; NV]) {
        let mut q = [0.0; NQ];
        let mut v = [0.0; NV];
        q[0..3].copy_from_slice(&self.base_position);
        q[3..7].copy_from_slice(&self.base_orientation_xyzw);
        q[7..].copy_from_slice(&self.joint_q);
        let rot = crate::conventions::quat_from_xyzw(&self.base_orientation_xyzw);
        let v_body = rot.inverse() * glam::DVec3::from_array(self.base_linear_velocity_world);
        v[0..3].copy_from_slice(&v_body.to_array());
        v[3..6].copy_from_slice(&self.base_angular_velocity_body);
        v[6..].copy_from_slice(&self.joint_dq);
        (q, v)
    }

    /// Fill the base and joint fields from a state in the solver's layout (inverse of [`Self::to_qv`]).
    pub fn set_from_qv(&mut self, q: &[f64; NQ], v: &[f64; NV]) {
        self.base_position.copy_from_slice(&q[0..3]);
        self.base_orientation_xyzw.copy_from_slice(&q[3..7]);
        self.joint_q.copy_from_slice(&q[7..]);
        let rot = crate::conventions::quat_from_xyzw(&self.base_orientation_xyzw);
        let v_world = rot * glam::DVec3::new(v[0], v[1], v[2]);
        self.base_linear_velocity_world = v_world.to_array();
        self.base_angular_velocity_body.copy_from_slice(&v[3..6]);
        self.joint_dq.copy_from_slice(&v[6..]);
    }

    /// Whether every bit of `flags` is set in `health_flags`.
    pub fn has_health(&self, flags: u32) -> bool {
        self.health_flags & flags == flags
    }
}

impl Validate for EstimatedState {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        check_finite(|| "base_position".into(), &self.base_position)?;
        check_quaternion(|| "base_orientation_xyzw".into(), &self.base_orientation_xyzw)?;
        check_finite(|| "base_linear_velocity_world".into(), &self.base_linear_velocity_world)?;
        check_finite(|| "base_angular_velocity_body".into(), &self.base_angular_velocity_body)?;
        check_finite(|| "joint_q".into(), &self.joint_q)?;
        check_finite(|| "joint_dq".into(), &self.joint_dq)?;
        for (i, f) in self.foot_position_world.iter().enumerate() {
            check_finite(|| format!("foot_position_world[{i}]"), f)?;
        }
        check_finite(|| "contact_probability".into(), &self.contact_probability)?;
        if let Some(i) = self.contact_probability.iter().position(|p| !(0.0..=1.0).contains(p)) {
            return Err(ValidationError::OutOfRange {
                field: format!("contact_probability[{i}]"),
                value: self.contact_probability[i] as u64,
                max: 1,
            });
        }
        check_finite(|| "covariance_diagonal".into(), &self.covariance_diagonal)?;
        check_range(|| "contact_mask".into(), self.contact_mask as u64, 0b1111)?;
        if self.health_flags & !HEALTH_ALL != 0 {
            return Err(ValidationError::UnknownCode { field: "health_flags".into(), code: self.health_flags });
        }
        Ok(())
    }
}

/// The simulator's true state, in the [`EstimatedState`] layout on its own service, so a consumer
/// can run on ground truth before (or instead of) the estimator.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::GroundTruth")]
pub struct GroundTruth {
    /// The true state; `covariance_diagonal` is zero and `contact_probability` is 0 or 1.
    pub state: EstimatedState,
}

impl Validate for GroundTruth {
    fn validate(&self) -> Result<(), ValidationError> {
        self.state.validate()
    }
}
