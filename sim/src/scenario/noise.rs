//! Sensor readings of the simulated A1 and their noise.

use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use robot::{NUM_LEGS, NUM_MOTORS};
use serde::{Deserialize, Serialize};

use super::ScenarioError;

/// Zero-mean Gaussian noise on each sensor (standard deviations), drawn from the scenario's
/// seeded generator.
///
/// The default profile ("A1-like"; Unitree publishes no figures, these are the orders of
/// magnitude of the A1's parts): encoders 2e-4 rad and 0.02 rad/s; gyroscope 0.01 rad/s;
/// accelerometer 0.1 m/s²; orientation 0.002 rad (a small rotation about a random axis);
/// foot force 2 N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct NoiseProfile {
    /// Off: readings are exact.
    pub enabled: bool,
    /// Joint position, rad.
    pub encoder_q_std: f64,
    /// Joint velocity, rad/s.
    pub encoder_dq_std: f64,
    /// Angular rate, rad/s.
    pub gyro_std: f64,
    /// Specific force, m/s².
    pub accel_std: f64,
    /// Orientation, rad.
    pub orientation_std: f64,
    /// Foot force, N.
    pub foot_force_std: f64,
}

impl Default for NoiseProfile {
    fn default() -> Self {
        Self {
            enabled: true,
            encoder_q_std: 2e-4,
            encoder_dq_std: 0.02,
            gyro_std: 0.01,
            accel_std: 0.1,
            orientation_std: 0.002,
            foot_force_std: 2.0,
        }
    }
}

impl NoiseProfile {
    /// No noise at all.
    pub const NONE: NoiseProfile =
        NoiseProfile { enabled: false, encoder_q_std: 0.0, encoder_dq_std: 0.0, gyro_std: 0.0, accel_std: 0.0, orientation_std: 0.0, foot_force_std: 0.0 };

    pub(crate) fn validate(&self) -> Result<(), ScenarioError> {
        let all = [self.encoder_q_std, self.encoder_dq_std, self.gyro_std, self.accel_std, self.orientation_std, self.foot_force_std];
        if all.iter().all(|x| x.is_finite() && *x >= 0.0) {
            Ok(())
        } else {
            Err(ScenarioError::Invalid { field: "noise".into(), why: "standard deviations must be finite and ≥ 0".into() })
        }
    }

    /// Adds the noise to `r` in place (nothing when disabled). Always draws the same number of
    /// samples, so one tick's noise never shifts another's.
    pub(crate) fn apply(&self, r: &mut SensorReading, rng: &mut ChaCha8Rng) {
        if !self.enabled {
            return;
        }
        let mut n = |std: f64| -> f64 {
            let z: f64 = StandardNormal.sample(rng);
            std * z
        };
        for i in 0..NUM_MOTORS {
            r.joint_q[i] += n(self.encoder_q_std);
            r.joint_dq[i] += n(self.encoder_dq_std);
        }
        for i in 0..3 {
            r.gyroscope[i] += n(self.gyro_std);
            r.accelerometer[i] += n(self.accel_std);
        }
        let axis_angle = Vector3::new(n(self.orientation_std), n(self.orientation_std), n(self.orientation_std));
        for f in r.foot_force.iter_mut() {
            *f += n(self.foot_force_std);
        }
        let q = r.quaternion_xyzw;
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
        let noisy = rot * UnitQuaternion::from_scaled_axis(axis_angle);
        r.quaternion_xyzw = [noisy.i, noisy.j, noisy.k, noisy.w];
    }
}

/// What the robot's sensors read after a tick (SDK order; the units of `LowState`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorReading {
    /// Joint positions, rad.
    pub joint_q: [f64; NUM_MOTORS],
    /// Joint velocities, rad/s.
    pub joint_dq: [f64; NUM_MOTORS],
    /// Joint accelerations over the tick, rad/s² (difference of exact velocities).
    pub joint_ddq: [f64; NUM_MOTORS],
    /// Torque each motor applied, N·m.
    pub tau_est: [f64; NUM_MOTORS],
    /// Base orientation, (x, y, z, w).
    pub quaternion_xyzw: [f64; 4],
    /// Angular velocity in the IMU (= base) frame, rad/s.
    pub gyroscope: [f64; 3],
    /// Specific force in the IMU frame, m/s² (+9.81 along z at rest).
    pub accelerometer: [f64; 3],
    /// Normal contact force per foot, N.
    pub foot_force: [f64; NUM_LEGS],
}
