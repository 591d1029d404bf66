//! The Hybrid LQR tracker (paper IV-D, Fig. 3): the fast loop below the planner.
//!
//! - [`TrackingLaw`]: follows the newest [`msgs::Trajectory`] at each estimate with
//!   u = u_ref + K·(x ⊖ x_ref), zero-order hold of u and K per knot, manifold interpolation of the
//!   reference state within a hybrid segment, the mode-mismatch rule of III-D from the plan's
//!   transition records, and the motor split of [`split`] (joint diagonal to the boards' kp/kd,
//!   everything else as feedforward at the tracker's rate).
//! - [`StandPlanner`]: the stand-and-balance fallback — gravity-compensating torques for
//!   four-foot stance and a finite-horizon Riccati gain on the stance linearisation,
//!   re-anchored at the robot's current x, y and yaw.
//! - [`chart`]: the topics' state layout and gain chart on the `dynamics` model.
//!
//! The `tracker` process wraps these with its liveness rules (see its `--help`).

pub mod chart;
pub mod handover;
pub mod law;
pub mod split;
pub mod stand;
pub mod sway;

pub use handover::Handover;
pub use law::{Following, LawOutput, TrackingLaw};
pub use stand::{StandConfig, StandPlanner, StandReference};
