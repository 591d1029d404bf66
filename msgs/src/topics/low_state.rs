//! `LowState`: the robot's raw sensors, published by the bridge (hal or sim_bridge).

use iceoryx2::prelude::ZeroCopySend;
use robot::{NUM_LEGS, NUM_MOTORS};

use crate::header::Header;
use crate::validate::{check_finite, check_header, check_quaternion, ValidationError, Validate};

/// Where a `LowState` comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StateSource {
    /// No source set (an all-zero sample).
    Unknown = 0,
    /// The simulator (`sim_bridge`).
    Simulation = 1,
    /// The real robot (`hal`).
    Hardware = 2,
    /// A recording played back (`replay`).
    Replay = 3,
}

impl StateSource {
    /// Decode a wire code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Unknown),
            1 => Some(Self::Simulation),
            2 => Some(Self::Hardware),
            3 => Some(Self::Replay),
            _ => None,
        }
    }
}

/// One motor's measured state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::MotorState")]
pub struct MotorState {
    /// Joint position, rad (joint side, after the gearbox).
    pub q: f64,
    /// Joint velocity, rad/s.
    pub dq: f64,
    /// Joint acceleration, rad/s² (the A1 reports it unscaled as an integer).
    pub ddq: f64,
    /// Estimated joint torque, N·m.
    pub tau_est: f64,
    /// Motor temperature, °C.
    pub temperature: f32,
    /// Motor mode reported by the board (`robot::wire::MODE_*`).
    pub motor_mode: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 3],
}

/// The inertial measurement unit.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::Imu")]
pub struct Imu {
    /// Orientation of the IMU (= trunk) frame in the world, as (x, y, z, w). Note that the A1's SDK
    /// sends (w, x, y, z); the bridge reorders.
    pub quaternion_xyzw: [f64; 4],
    /// Angular velocity in the IMU frame, rad/s.
    pub gyroscope: [f64; 3],
    /// Specific force in the IMU frame, m/s²: +9.81 along z when the robot stands still and level.
    pub accelerometer: [f64; 3],
}

/// Raw sensor state of the robot, one sample per bridge tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::LowState")]
pub struct LowState {
    /// Common header.
    pub header: Header,
    /// Robot time of this sample, ns. The bridge is the stack's only clock: hal unwraps the A1's
    /// 32-bit µs tick, sim_bridge counts simulated time.
    pub robot_time_ns: u64,
    /// Motors in SDK order (FR, FL, RR, RL × hip, thigh, calf).
    pub motors: [MotorState; NUM_MOTORS],
    /// IMU sample.
    pub imu: Imu,
    /// Foot contact force per leg (FR, FL, RR, RL), N (the bridge converts sensor counts).
    pub foot_force: [f64; NUM_LEGS],
    /// [`StateSource`] code.
    pub source: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

impl Default for LowState {
    fn default() -> Self {
        Self {
            header: Header::default(),
            robot_time_ns: 0,
            motors: [MotorState::default(); NUM_MOTORS],
            imu: Imu::default(),
            foot_force: [0.0; NUM_LEGS],
            source: 0,
            _pad: [0; 7],
        }
    }
}

impl Validate for LowState {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        for (i, m) in self.motors.iter().enumerate() {
            check_finite(|| format!("motors[{i}].q"), &[m.q])?;
            check_finite(|| format!("motors[{i}].dq"), &[m.dq])?;
            check_finite(|| format!("motors[{i}].ddq"), &[m.ddq])?;
            check_finite(|| format!("motors[{i}].tau_est"), &[m.tau_est])?;
        }
        check_quaternion(|| "imu.quaternion_xyzw".into(), &self.imu.quaternion_xyzw)?;
        check_finite(|| "imu.gyroscope".into(), &self.imu.gyroscope)?;
        check_finite(|| "imu.accelerometer".into(), &self.imu.accelerometer)?;
        check_finite(|| "foot_force".into(), &self.foot_force)?;
        if StateSource::from_code(self.source).is_none() {
            return Err(ValidationError::UnknownCode { field: "source".into(), code: self.source as u32 });
        }
        Ok(())
    }
}
