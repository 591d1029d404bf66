//! The Convex MPC and Instant QP baselines (`centroidal`) as drop-in **planners** of the hilqr
//! stack (issue 16 item 2): they subscribe `EstimatedState`, run the controller's 1 kHz tick at
//! each estimate and publish it as a `Trajectory` for the tracker, so that the tracker stays the
//! only writer of `LowCmd` (and the one safety path) and a stack swaps planners by swapping one
//! process.
//!
//! - [`encode`]: one tick as knots (stance torques −Jᵀf as feedforward, swing joint targets with
//!   the Cartesian law's diagonal joint PD in K, knot 0 equal to the controller's command at the
//!   estimate);
//! - [`planner`]: the estimate → tick → plan logic without IPC, and the settings file;
//! - [`process`]: the process shared by the `convex_mpc` and `instant_qp` binaries.
//!
//! `tests/faithful.rs` runs the same trot with the leg control in-process and through the
//! encoding and the tracker's law.
#![warn(missing_docs)]

pub mod encode;
pub mod planner;
pub mod process;

pub use planner::{BaselinePlanner, PlannerConfig};
