//! HiLQR MPC on the Unitree A1 (paper Sec. III-IV): the pieces that make the robot-free
//! `hilqr` solver plan the whole A1 through contact changes.
//!
//! - [`system::A1`] — the A1 as a `hilqr::HybridSystem<37, 36, 12>`: stance-set modes, stance
//!   dynamics flows, touchdown/liftoff guards, impact resets, analytic saltation matrices with
//!   their fallbacks, the discrete step the backward pass linearises ([`step`]).
//! - [`rollout::SimRollout`] — the line search's rollout engine over the time-stepping
//!   simulator: the policy at every substep through the tracker's motor split, debounced
//!   contact masks as modes, per-foot forces per knot.
//!
//! Layout: states and inputs in the model's joint order ([`dynamics::chart`]); the SDK order
//! appears only where the planner talks to topics.
#![warn(missing_docs)]

pub mod cost;
pub mod gait;
pub mod grasp;
pub mod mpc;
pub mod prediction;
pub mod problem;
pub mod rollout;
pub mod start;
pub mod step;
pub mod system;
pub mod target;

pub use cost::{A1Cost, A1Weights, CostTerms};
pub use gait::{Gait, GaitError, GaitEvent, GaitKnot};
pub use mpc::{Mpc, MpcSettings};
pub use problem::{A1Solver, ProblemError, ProblemSettings, TrackingProblem};
pub use rollout::{SimRollout, SimRolloutSettings};
pub use start::{Settled, StartProjector};
pub use step::StepModel;
pub use system::{A1Data, A1Settings, FootSlip, Torques, A1};
pub use target::Stand;
