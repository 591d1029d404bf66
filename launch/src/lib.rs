//! The launcher: starts a stack of hilqr processes from a TOML stack file (binaries, arguments,
//! prefix), tags and streams their logs, restarts crashed processes if asked, stops everything on
//! Ctrl-C, and owns a finite scenario — it exits when the scenario's `End` event arrives (or its
//! timeout passes), after flushing every child's output, and prints a summary (`--json`: one JSON
//! object on the last line, after all child output).
//!
//! Children contribute to the summary by printing `HILQR_SUMMARY {json}` on stdout.

pub mod binaries;
pub mod soak;
pub mod stack;
pub mod supervisor;
pub mod systemd;
pub mod variant;

pub use stack::{ProcessSpec, RestartPolicy, ScenarioSpec, StackSpec, DEFAULT_STACK, DEMO_STACK};
pub use supervisor::{Outcome, Supervisor, SUMMARY_MARKER};
pub use variant::{FifoMode, RunOptions, StackClock};
