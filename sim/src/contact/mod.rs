//! Velocity-level Coulomb contact between the foot spheres and flat ground
//! (Stewart–Trinkle / Anitescu–Potra).
//!
//! Per step, with `v_free` the velocity the robot would reach without contact and `J` the stacked
//! world-aligned Jacobians of the active feet (3 rows each: x, y, z), the foot velocities after
//! the step are `u = J v_free + G λ` with the Delassus matrix `G = J M̃⁻¹ Jᵀ` (M̃ the mass matrix
//! with the implicit motor terms) and λ the contact impulses (N·s, world frame). Each active foot
//! obeys, with gap φ and normal target `b = φ/dt` (φ ≥ 0) or `b = β φ/dt` (φ < 0):
//!
//! - `u_z + b ≥ 0 ⊥ λ_z ≥ 0` (no penetration at the end of the step; a foot above ground is
//!   "speculative": it is stopped exactly at the surface, so impacts are inelastic);
//! - `‖λ_xy‖ ≤ μ λ_z`, and `u_xy = 0` while strictly inside the cone (stick), sliding otherwise.
//!
//! The feet are the sphere centres of the `dynamics` model (the planner's stance model constrains
//! the same points); the gap is measured at the sphere's lowest point.
//!
//! [`pgs`] solves this: first an exact solve assuming the previously loaded feet stick (what a
//! standing robot needs for zero creep), then, if that breaks a constraint, projected block
//! Gauss–Seidel with a fixed sweep budget, warm-started from the previous step.

pub mod pgs;

use nalgebra::{SMatrix, SVector};
use robot::NUM_LEGS;

/// Rows of the largest contact problem (4 feet × 3).
pub const MAX_ROWS: usize = 3 * NUM_LEGS;

/// One step's contact problem, in active-foot slots (slot s = rows 3s..3s+3).
#[derive(Debug, Clone)]
pub struct ContactProblem {
    /// Active feet.
    pub count: usize,
    /// Foot (SDK leg) of each slot.
    pub foot: [usize; NUM_LEGS],
    /// Delassus matrix `J M̃⁻¹ Jᵀ` (top-left `3·count` block used, both triangles), m/s per N·s.
    pub delassus: SMatrix<f64, MAX_ROWS, MAX_ROWS>,
    /// Foot velocities without contact `J v_free`, world frame, m/s.
    pub u_free: SVector<f64, MAX_ROWS>,
    /// Normal target b per slot (`u_z + b ≥ 0`), m/s.
    pub normal_bias: [f64; NUM_LEGS],
    /// Friction coefficient μ.
    pub friction: f64,
}

impl Default for ContactProblem {
    fn default() -> Self {
        Self {
            count: 0,
            foot: [0; NUM_LEGS],
            delassus: SMatrix::zeros(),
            u_free: SVector::zeros(),
            normal_bias: [0.0; NUM_LEGS],
            friction: 0.0,
        }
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
