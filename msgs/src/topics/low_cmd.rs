//! `LowCmd`: per-motor commands from the tracker to the bridge.

use iceoryx2::prelude::ZeroCopySend;
use robot::NUM_MOTORS;

use crate::header::Header;
use crate::validate::{check_finite, check_header, ValidationError, Validate};

/// One motor's command, as the A1's motor board applies it:
/// τ = tau + kp·(q − q_meas) + kd·(dq − dq_meas).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::MotorCmd")]
pub struct MotorCmd {
    /// Desired joint position, rad (or `robot::wire::POS_STOP_F` to disable the position loop).
    pub q: f64,
    /// Desired joint velocity, rad/s (or `robot::wire::VEL_STOP_F` to disable the velocity loop).
    pub dq: f64,
    /// Feedforward torque, N·m.
    pub tau: f64,
    /// Position gain, N·m/rad, ≥ 0.
    pub kp: f64,
    /// Velocity gain, N·m·s/rad, ≥ 0.
    pub kd: f64,
    /// Motor mode (`robot::wire::MODE_SERVO` or `MODE_DAMPING`).
    pub motor_mode: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

/// Commands for all 12 motors, and what they answer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::LowCmd")]
pub struct LowCmd {
    /// Common header.
    pub header: Header,
    /// Motors in SDK order.
    pub motors: [MotorCmd; NUM_MOTORS],
    /// `header.seq` of the `EstimatedState` this command answers.
    pub estimated_state_seq: u64,
    /// Robot time of that state, ns (the bridge subtracts it from its clock for end-to-end latency).
    pub robot_time_ns: u64,
    /// `trajectory_id` of the `Trajectory` being tracked (0: none, e.g. the stand fallback).
    pub trajectory_id: u64,
    /// `t0_robot_ns` of that `Trajectory` (0: none). With `plan_final`, what the lock-step
    /// gate of a simulated bridge waits for: a final plan that starts at or after the state.
    pub plan_t0_robot_ns: u64,
    /// 1 if that `Trajectory` is a final plan (`Trajectory::final_plan`), else 0.
    pub plan_final: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

impl Default for LowCmd {
    fn default() -> Self {
        Self {
            header: Header::default(),
            motors: [MotorCmd::default(); NUM_MOTORS],
            estimated_state_seq: 0,
            robot_time_ns: 0,
            trajectory_id: 0,
            plan_t0_robot_ns: 0,
            plan_final: 0,
            _pad: [0; 7],
        }
    }
}

impl Validate for LowCmd {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        for (i, m) in self.motors.iter().enumerate() {
            for (name, v) in [("q", m.q), ("dq", m.dq), ("tau", m.tau), ("kp", m.kp), ("kd", m.kd)] {
                check_finite(|| format!("motors[{i}].{name}"), &[v])?;
            }
            if m.kp < 0.0 || m.kd < 0.0 {
                let name = if m.kp < 0.0 { "kp" } else { "kd" };
                return Err(ValidationError::Negative { field: format!("motors[{i}].{name}") });
            }
        }
        Ok(())
    }
}
