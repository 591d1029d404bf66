//! State estimation for the hilqr stack (the `estimator` process is a thin loop around this).
//!
//! - [`Estimator`]: orientation from the IMU quaternion (initial yaw removed), angular velocity from
//!   the gyroscope, contacts from foot force ([`ContactDetector`]), base position and velocity and
//!   the four foot contact points from the MIT Cheetah-Software linear Kalman filter ([`LinearKf`],
//!   a1.md C.2) driven by the IMU's specific force and corrected by leg kinematics (from the
//!   `dynamics` crate), joint states passed through.
//! - Per-leg trust comes from the contact probability rather than a gait phase: a contact-implicit
//!   controller has no gait schedule. Unloaded or swinging legs get their noise inflated.
//! - `degraded` is set while no foot is in contact (dead reckoning on the IMU alone);
//!   `stale input` on predictions made while `LowState` is late.
//!
//! Noise defaults are Cheetah-Software's ([`KfConfig`]); every setting is in the TOML config.

pub mod config;
pub mod contact;
pub mod estimator;
pub mod kf;

pub use config::{ContactConfig, EstimatorConfig, KfConfig, ProcessConfig};
pub use contact::ContactDetector;
pub use estimator::{Estimator, EstimatorError, TimeJump, MAX_GAP_NS, TIME_RESET_FLAG_NS};
pub use kf::{LegMeasurement, LinearKf};
