//! The safety layer between the stack's `LowCmd` and the wire, as pure functions and one state
//! machine, so every rule is unit-tested without a socket:
//!
//! - [`limits`]: the packets the layer sends on its own (passive, damping) and the joint
//!   position / velocity / torque clamps from the `robot` crate;
//! - [`power`]: the SDK's PowerProtect (Σ|τ·dq| above a limit for more than 5 of the last cycles);
//! - [`supervisor`]: which of passive, damping or the stack's command goes out this cycle.

pub mod limits;
pub mod power;
pub mod supervisor;

pub use limits::{apply_limits, classify, damping_datagram, CommandKind, LimitReport};
pub use power::PowerProtect;
pub use supervisor::{Action, DampingReason, Latch, SafetyConfig, Supervisor, Transition};
