//! Exponential and logarithm maps of SO(3) and SE(3), with their right Jacobians, in Pinocchio's
//! conventions (twists ordered (linear, angular), right-trivialised: `exp(ξ + δ) ≈ exp(ξ)·exp(Jr(ξ) δ)`).

pub mod se3;
pub mod so3;

pub use se3::{exp6, jexp6, jlog6, log6};
pub use so3::{exp3, jexp3, jlog3, log3, quaternion_from_matrix, quaternion_to_matrix};
