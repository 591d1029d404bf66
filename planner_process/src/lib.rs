//! The HiLQR MPC planner process (issue 15): `EstimatedState` in, `Trajectory` out.
//!
//! - [`config`]: the settings file and the two clocks (lock-step, real time);
//! - [`gait`]: the walking target from a `gait_reference` file;
//! - [`admit`]: which estimates are planned from, and when plans are withheld (bad input);
//! - [`pack`]: a HiLQR iterate as a `Trajectory` (knots, gains and forces in the SDK chart,
//!   transition records with the masks around each event and their reference extensions);
//! - [`worker`]: the solver thread on the planner's own rayon pool.
//!
//! The binary (`planner`) owns the iceoryx2 ports on its main thread and publishes what the
//! worker hands back: every improved iterate (real time) and the final plan of each solve.
#![warn(missing_docs)]

pub mod admit;
pub mod config;
pub mod gait;
pub mod pack;
pub mod worker;

pub use admit::{Admission, Skip};
pub use config::{Clock, PlannerConfig};
pub use pack::{PackError, PlanMeta, PlanPacker};
