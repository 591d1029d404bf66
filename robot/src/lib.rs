//! The Unitree A1's fixed facts, defined once for the whole stack.
//!
//! Every crate that needs a limit, an index or a wire range reads it from here, so no number is
//! written twice: `msgs` (topic conventions), `dynamics` (the URDF is checked against these
//! values), `sim` (motor model), `hal` (wire encoding and safety clamps) and `tracker` (gain
//! split). The crate has no dependencies so that the hardware bridge never pulls in the dynamics.
//!
//! Sources are the research notes in `shared/reference/a1.md` (section numbers in the docs below).
//!
//! ```
//! use robot::{Leg, JointKind, motor_index, MOTOR_NAMES};
//! let i = motor_index(Leg::RearLeft, JointKind::Calf);
//! assert_eq!(i, 11);
//! assert_eq!(MOTOR_NAMES[i], "RL_calf_joint");
//! ```
#![deny(missing_docs)]

pub mod attitude;
pub mod fall;
pub mod limits;
pub mod motors;
pub mod physics;
pub mod pose;
pub mod split;
pub mod stats;
pub mod wire;

pub use limits::*;
pub use motors::*;
pub use physics::*;
pub use pose::*;
