//! What a step reports besides the new state.

use nalgebra::Vector3;
use robot::{NUM_LEGS, NUM_MOTORS};

use crate::contact::body::NUM_BODY_POINTS;
use crate::contact::SolveInfo;

/// A step that was rolled back (the quarantine): q and v kept their previous values.
#[derive(Debug, Clone, PartialEq)]
pub enum StepFault {
    /// The new state would have been non-finite or faster than `max-speed`.
    NonFiniteState,
    /// A `dynamics` call failed (e.g. a degenerate quaternion).
    Dynamics(dynamics::DynamicsError),
}

/// Outputs of one step. Per-foot arrays are in SDK leg order, per-motor arrays in SDK motor order,
/// per-body-point arrays in the order of [`crate::contact::body`] (trunk corners, hips, thigh
/// shoulders, knees; [`crate::contact::body::index`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReport {
    /// Feet whose normal force exceeded `contact.force-threshold` (bit i = SDK leg i).
    pub contact_mask: u8,
    /// Mean contact force on each foot over the step, world frame, N (impulse / dt).
    pub contact_force: [Vector3<f64>; NUM_LEGS],
    /// Foot sphere centres at the start of the step, world frame, m.
    pub foot_position: [Vector3<f64>; NUM_LEGS],
    /// Gap between each foot's lowest point and the ground at the start of the step, m.
    pub gap: [f64; NUM_LEGS],
    /// Body points whose normal force exceeded `contact.force-threshold` (bit i = body point i):
    /// the trunk, a hip, a thigh or a knee touches the ground.
    pub body_contact_mask: u32,
    /// Mean contact force on each body point over the step, world frame, N (impulse / dt).
    pub body_contact_force: [Vector3<f64>; NUM_BODY_POINTS],
    /// Gap between each body point's lowest point and the ground at the start of the step, m.
    pub body_gap: [f64; NUM_BODY_POINTS],
    /// Deepest penetration of any contact point, foot or body, at the start of the step
    /// (max(0, −gap)), m.
    pub max_penetration: f64,
    /// Torque each motor applied over the step, N·m.
    pub applied_torque: [f64; NUM_MOTORS],
    /// Bit i: motor i ran at its torque–speed envelope.
    pub saturated_mask: u16,
    /// Bit i: motor i's command was invalid and it applied no torque.
    pub invalid_command_mask: u16,
    /// Set when the step was rolled back.
    pub fault: Option<StepFault>,
    /// Contact solver outcome of the last saturation pass.
    pub solve: SolveInfo,
    /// Saturation passes used (1 unless a motor hit its envelope during the step).
    pub passes: usize,
}
