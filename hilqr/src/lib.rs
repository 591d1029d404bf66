//! # hilqr — Hybrid iLQR on state manifolds
//!
//! A generic implementation of Hybrid iLQR (N. J. Kong, C. Li, G. Council, A. M. Johnson,
//! *Hybrid iLQR Model Predictive Control for Contact Implicit Stabilization on Legged Robots*,
//! Sec. II-III) and the paper's four trajectory-optimisation examples (Sec. V).
//!
//! * [`system`] — the [`HybridSystem`] trait (Def. 1): modes, flows, guards, resets on a state
//!   manifold, every Jacobian in tangent coordinates;
//! * [`saltation`] — the saltation matrix (eq. 1) built from those pieces, and the D_xR variant;
//! * [`integrator`] — the event-driven integrator (eq. 22-24);
//! * [`solver`] — Hybrid iLQR: hybrid backward pass (eq. 29-33, Ξ or D_xR), both step
//!   linearisations, reference extensions (III-D), LM regularisation, backtracking line search,
//!   a [`SolveStatus`] instead of errors, per-iteration history;
//! * [`cost`] — objectives (running, terminal, transition costs of eq. 25), with mode-aware
//!   forms for the hybrid cost update;
//! * [`rollout`] — the batch-rollout interface the line search uses (closed-loop policies,
//!   substeps, preallocated buffers, a thread pool passed in) and its event-driven default;
//! * [`mpc`] — HiLQR MPC (Sec. IV): tracking cost eq. 34-35, hybrid cost update, warm starts
//!   by rotating buffers, the reference's gain schedule, parallel line search, budgets;
//! * [`systems`] — the paper's examples: bouncing ball (V-A), spring-damper ball (V-B), curved
//!   surface (V-C), perching quadcopter on a state manifold with θ on the circle (V-D);
//! * [`conformance`] — the generic finite-difference test suite every system passes.
//!
//! Dimensions are const generics (`NX` embedding, `NDX` tangent, `NU` inputs), so the knot loop
//! runs on fixed-size nalgebra types with no allocation and no dynamic dispatch.
//!
//! ```
//! use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
//! use hilqr::systems::BallMode;
//! use hilqr::SolveStatus;
//!
//! // Table I, row "1 bounce optimal, 1 seeded, Ξ".
//! let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
//! let report = solver.solve(&x0, BallMode::Falling, &seed)?;
//! assert_eq!(report.status, SolveStatus::Converged);
//! assert!((report.cost - 42.5).abs() < 1.0); // the paper reports 42.5
//! // The solution keeps its single bounce: Falling → Rising at impact, → Falling at the apex.
//! assert_eq!(solver.trajectory().mode_sequence()[..2], [BallMode::Falling, BallMode::Rising]);
//! # Ok::<(), hilqr::SolverError>(())
//! ```
#![warn(missing_docs)]
#![allow(non_snake_case)]

pub mod conformance;
pub mod cost;
pub mod dual;
pub mod integrator;
pub mod mpc;
pub mod rollout;
pub mod saltation;
pub mod solver;
pub mod system;
pub mod systems;
pub mod trajectory;

pub use cost::{Cost, InputEffortCost};
pub use integrator::{Event, IntegrateError, IntegratorSettings, StepMethod};
pub use saltation::TransitionLinearization;
pub use solver::{ExtensionRule, LineSearchMode, LineSearchSelection, SolveReport, SolveStatus, Solver, SolverError, SolverSettings, StepLinearization};
pub use rollout::{BatchRollout, EventDrivenRollout};
pub use system::HybridSystem;
pub use trajectory::Trajectory;
