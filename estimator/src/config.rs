//! Estimator settings, with the MIT Cheetah-Software values as defaults (a1.md C.2).

use serde::{Deserialize, Serialize};

/// Noise settings of the linear Kalman filter. The scalings are Cheetah-Software's
/// `LinearKFPositionVelocityEstimator` parameters (identical in its Mini Cheetah and Cheetah 3
/// YAML files); the base matrices are Q0 = blockdiag(dt/20·I₃, dt·g/20·I₃ (g = `robot::GRAVITY`; Cheetah-Software writes 9.8), dt·I₁₂) and R0 = I.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct KfConfig {
    /// Scales the base-position process noise (Cheetah `imu_process_noise_position`).
    pub imu_process_noise_position: f64,
    /// Scales the base-velocity process noise (Cheetah `imu_process_noise_velocity`).
    pub imu_process_noise_velocity: f64,
    /// Scales the foot-position process noise (Cheetah `foot_process_noise_position`).
    pub foot_process_noise_position: f64,
    /// Std-dev scale of the leg-kinematics position measurement (Cheetah `foot_sensor_noise_position`).
    pub foot_sensor_noise_position: f64,
    /// Scale of the leg-odometry velocity measurement (Cheetah `foot_sensor_noise_velocity`).
    pub foot_sensor_noise_velocity: f64,
    /// Scale of the foot-height (flat ground) measurement (Cheetah `foot_height_sensor_noise`).
    pub foot_height_sensor_noise: f64,
    /// Noise multiplier at zero trust: a leg with trust t gets (1 + (1 − t)·this) (Cheetah: 100).
    pub untrusted_noise_gain: f64,
    /// Initial covariance diagonal (Cheetah: 100).
    pub initial_covariance: f64,
    /// Height of the flat ground, m.
    pub ground_height: f64,
}

impl Default for KfConfig {
    fn default() -> Self {
        Self {
            imu_process_noise_position: 0.02,
            imu_process_noise_velocity: 0.02,
            foot_process_noise_position: 0.002,
            foot_sensor_noise_position: 0.001,
            foot_sensor_noise_velocity: 0.1,
            foot_height_sensor_noise: 0.001,
            untrusted_noise_gain: 100.0,
            initial_covariance: 100.0,
            ground_height: 0.0,
        }
    }
}

/// Contact detection from foot force. Defaults: contact at 12.5 N, swing below 8 N — a standing
/// A1 carries about 31 N per foot, and a swaying or pushed one can unload a side to ~10 N while the
/// foot still holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct ContactConfig {
    /// Force below which the contact probability is 0, N.
    pub force_offset_n: f64,
    /// Force ramp above the offset over which the probability rises to 1, N.
    pub force_ramp_n: f64,
    /// Probability at which a leg switches to contact.
    pub on_probability: f64,
    /// Probability at which a leg switches to swing (below `on_probability`: hysteresis).
    pub off_probability: f64,
    /// A switch must persist this long before it is reported, ms (at most 3 ms: longer makes every
    /// touchdown look late to the tracker).
    pub debounce_ms: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self { force_offset_n: 5.0, force_ramp_n: 15.0, on_probability: 0.5, off_probability: 0.2, debounce_ms: 2.0 }
    }
}

/// Everything the estimator process reads from its TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Kalman filter noise.
    pub kf: KfConfig,
    /// Contact detection.
    pub contact: ContactConfig,
    /// Process settings.
    pub process: ProcessConfig,
}

/// Liveness settings of the estimator process.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct ProcessConfig {
    /// Without a LowState for this long (wall clock), publish predictions flagged `stale input`, ms.
    pub stale_timeout_ms: f64,
    /// Period of prediction-only samples while the input is stale, ms.
    pub predict_period_ms: f64,
}

impl Default for ProcessConfig {
    fn default() -> Self {
        Self { stale_timeout_ms: 20.0, predict_period_ms: 2.0 }
    }
}

impl ContactConfig {
    /// Reject settings the detector cannot honour.
    pub fn check(&self) -> Result<(), String> {
        if !(self.debounce_ms >= 0.0 && self.debounce_ms <= 3.0) {
            return Err(format!("contact.debounce-ms = {} must be within [0, 3]", self.debounce_ms));
        }
        if self.force_ramp_n <= 0.0 {
            return Err("contact.force-ramp-n must be positive".into());
        }
        if !(self.off_probability < self.on_probability) {
            return Err("contact.off-probability must be below contact.on-probability".into());
        }
        Ok(())
    }
}
