//! The walking reference HiLQR MPC tracks (issue 16 item 4, `shared/reference/planner.md` §4):
//! the Convex MPC trot of the `convex_walk` stack (`baselines/config/walk.toml`: stand 0.5 s,
//! trot 0.4 s period at 50 % duty, diagonal pairs, ramp at 0.2 m/s² to 0.2 m/s) run without
//! perturbation on the simulator with the leg control in-process, recorded every 1 ms tick and
//! converted into uniform 10 ms knots.
//!
//! - [`format`]: the versioned file ([`GaitReference`], JSON) and its structural validation;
//! - [`generate`]: the deterministic generator (same bytes on every run);
//! - [`check`]: the four checks (one-knot residual, two events per foot per stride, Σ GRF_z ≈ m·g
//!   over strides, a 6 s time-varying LQR rollout from the first state without falling);
//! - [`tvlqr`]: the TV-LQR gains on the simulator's one-knot map.
#![warn(missing_docs)]

pub mod check;
pub mod format;
pub mod generate;
pub mod tvlqr;

pub use check::{check, CheckReport};
pub use format::{ContactKind, Event, FormatError, GaitReference, Knot, Meta, Terminal, SCHEMA_VERSION};
pub use generate::{generate, GenerateError};

/// Where the committed reference lives, relative to the workspace root.
pub const DEFAULT_FILE: &str = "gait_reference/refs/trot_0p2.json";
