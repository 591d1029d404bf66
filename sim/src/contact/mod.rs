//! Velocity-level Coulomb contact between the robot's collision spheres and flat ground
//! (Stewart–Trinkle / Anitescu–Potra).
//!
//! The contact points are the foot spheres (points `0..4`, SDK leg order) and the body points
//! ([`body`]: trunk box corners, hips, thigh shoulders, knees; points `4..`), all spheres fixed
//! to a body (radius 0 for a box corner), touching the ground at their lowest point — exact for
//! boxes, spheres and capsules on flat ground. Per step, with `v_free` the velocity the robot
//! would reach without contact and `J` the stacked world-aligned Jacobians of the active points
//! (3 rows each: x, y, z), the point velocities after the step are `u = J v_free + G λ` with the
//! Delassus matrix `G = J M̃⁻¹ Jᵀ` (M̃ the mass matrix with the implicit motor terms) and λ the
//! contact impulses (N·s, world frame). Each active point obeys, with gap φ and normal target
//! `b = φ/dt` (φ ≥ 0) or `b = β φ/dt` (φ < 0):
//!
//! - `u_z + b ≥ 0 ⊥ λ_z ≥ 0` (no penetration at the end of the step; a point above ground is
//!   "speculative": it is stopped exactly at the surface, so impacts are inelastic);
//! - `‖λ_xy‖ ≤ μ λ_z`, and `u_xy = 0` while strictly inside the cone (stick), sliding otherwise.
//!
//! A point is active when its predicted gap `φ + dt·min(u_z, 0)` is below `contact.margin`, the
//! same rule for feet and body, so a robot on its feet solves the same problem as without body
//! points. The feet are the sphere centres of the `dynamics` model (the planner's stance model
//! constrains the same points).
//!
//! [`pgs`] solves this: first an exact solve assuming the previously loaded points stick (what a
//! standing robot needs for zero creep), then, if that breaks a constraint, projected block
//! Gauss–Seidel with a fixed sweep budget, warm-started from the previous step.

pub mod body;
pub mod pgs;

use nalgebra::{SMatrix, SVector};
use robot::NUM_LEGS;

/// Contact points: the feet, then the body points.
pub const MAX_CONTACTS: usize = NUM_LEGS + body::NUM_BODY_POINTS;

/// Rows of the largest contact problem (every point × 3).
pub const MAX_ROWS: usize = 3 * MAX_CONTACTS;

/// One step's contact problem, in active-point slots (slot s = rows 3s..3s+3).
#[derive(Debug, Clone)]
pub struct ContactProblem {
    /// Active points.
    pub count: usize,
    /// Contact point of each slot: foot (SDK leg) `0..4`, body point `b` as `4 + b`.
    pub point: [usize; MAX_CONTACTS],
    /// Delassus matrix `J M̃⁻¹ Jᵀ` (top-left `3·count` block used, both triangles), m/s per N·s.
    pub delassus: SMatrix<f64, MAX_ROWS, MAX_ROWS>,
    /// Point velocities without contact `J v_free`, world frame, m/s.
    pub u_free: SVector<f64, MAX_ROWS>,
    /// Normal target b per slot (`u_z + b ≥ 0`), m/s.
    pub normal_bias: [f64; MAX_CONTACTS],
    /// Friction coefficient μ.
    pub friction: f64,
}

impl Default for ContactProblem {
    fn default() -> Self {
        Self { count: 0, point: [0; MAX_CONTACTS], delassus: SMatrix::zeros(), u_free: SVector::zeros(), normal_bias: [0.0; MAX_CONTACTS], friction: 0.0 }
    }
}

/// How the last contact solve went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SolveInfo {
    /// The exact all-stick solve was accepted (no Gauss–Seidel sweep needed).
    pub direct: bool,
    /// Gauss–Seidel sweeps run.
    pub sweeps: usize,
}
