//! Centroidal baselines for the A1 (issue 16): **Convex MPC** (Di Carlo et al. 2018) and the
//! **Instant QP** (a one-step force QP), the two controllers the HiLQR MPC paper compares
//! against, with what they share: the single-rigid-body model ([`srbd`]), a trot scheduler
//! ([`gait`]), Raibert + capture-point footholds and swing trajectories ([`swing`]), leg
//! control from forces and swing targets through the foot Jacobians ([`legs`]), and the
//! controller that ties them together with its failure rule ([`controller`]). QPs are solved
//! with clarabel ([`qp`]).
//!
//! Sources, parameters and pitfalls: `shared/reference/baselines.md`.
//!
//! Errors never panic and never reach the motors as NaN: a failed solve holds the last forces,
//! then the controller stands ([`controller::Locomotion`]).
#![warn(missing_docs)]

pub mod controller;
pub mod gait;
pub mod iqp;
pub mod legs;
pub mod mpc;
pub mod qp;
pub mod srbd;
pub mod swing;

pub use controller::{Locomotion, PlannerKind, Settings, Stats};

use robot::NUM_MOTORS;

/// Why a solve or a tick failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ControlError {
    /// The QP has no feasible point.
    #[error("QP infeasible")]
    Infeasible,
    /// The solver stopped without a solution.
    #[error("QP solver failed: {0}")]
    SolverFailed(&'static str),
    /// NaN or infinity in the QP data or the result.
    #[error("non-finite QP data or result")]
    NonFiniteData,
    /// More variables or rows than the buffers hold.
    #[error("QP of {n} variables and {m} rows exceeds the buffers")]
    QpTooLarge {
        /// Variables.
        n: usize,
        /// Rows.
        m: usize,
    },
    /// No foot to push with.
    #[error("no stance foot")]
    NoStanceFeet,
    /// An input of the wrong size or with non-finite entries.
    #[error("bad input: {0}")]
    BadInput(&'static str),
    /// The rigid-body model could not be built.
    #[error("model: {0}")]
    Model(&'static str),
    /// A `dynamics` call failed.
    #[error("dynamics call failed")]
    Dynamics,
}

impl From<dynamics::DynamicsError> for ControlError {
    fn from(_: dynamics::DynamicsError) -> Self {
        ControlError::Dynamics
    }
}

/// A motor command in SDK order as the A1's boards take it: τ = tau + kp (q − q_meas) +
/// kd (dq − dq_meas).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Position targets, rad.
    pub q: [f64; NUM_MOTORS],
    /// Velocity targets, rad/s.
    pub dq: [f64; NUM_MOTORS],
    /// Feed-forward torques, N·m.
    pub tau: [f64; NUM_MOTORS],
    /// Position gains, N·m/rad.
    pub kp: [f64; NUM_MOTORS],
    /// Velocity gains, N·m·s/rad.
    pub kd: [f64; NUM_MOTORS],
    /// Whether this is the stand fallback.
    pub fallback: bool,
}

impl Command {
    /// Torques with joint damping `kd` toward zero joint velocity.
    pub fn torques(tau: &[f64; NUM_MOTORS], kd: f64) -> Self {
        Self { q: [0.0; NUM_MOTORS], dq: [0.0; NUM_MOTORS], tau: *tau, kp: [0.0; NUM_MOTORS], kd: [kd; NUM_MOTORS], fallback: false }
    }

    /// The stand fallback: a PD hold of the stand pose at Unitree's stance gains.
    pub fn stand() -> Self {
        Self {
            q: robot::STAND_POSE,
            dq: [0.0; NUM_MOTORS],
            tau: [0.0; NUM_MOTORS],
            kp: std::array::from_fn(|i| robot::STANCE_KP[i % 3]),
            kd: std::array::from_fn(|i| robot::STANCE_KD[i % 3]),
            fallback: true,
        }
    }

    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.q, self.dq, self.tau, self.kp, self.kd].iter().flatten().all(|x| x.is_finite())
    }
}
