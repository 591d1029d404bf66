//! Leg control: ground forces and swing targets to joint torques with the current Jacobians.
//!
//! The `dynamics` model keeps joints in Pinocchio's order; the foot Jacobian's columns are
//! picked per SDK motor through [`dynamics::MotorMap`], so the torques come out in SDK order
//! (FR, FL, RR, RL × hip, thigh, calf), the order of every command on the bus.
//!
//! - stance: τ_leg = −J_legᵀ f (the foot pushes the ground with −f so the ground pushes the
//!   body with f);
//! - swing: τ_leg = J_legᵀ (Kp (p_des − p) + Kd (v_des − v)) + the leg's gravity torques.

use nalgebra::{DMatrix, DVector, Vector3};
use robot::NUM_MOTORS;

/// Swing-leg gains (world axes) and the joint damping every motor gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegGains {
    /// Cartesian stiffness of a swing foot, N/m.
    pub kp: [f64; 3],
    /// Cartesian damping of a swing foot, N·s/m.
    pub kd: [f64; 3],
    /// Joint damping on the motor boards, N·m·s/rad.
    pub joint_kd: f64,
}

impl Default for LegGains {
    /// unitree_guide's A1 swing gains (400 N/m, 10 N·s/m) and MIT's 0.2 joint damping.
    fn default() -> Self {
        Self { kp: [400.0, 400.0, 400.0], kd: [10.0, 10.0, 10.0], joint_kd: 0.2 }
    }
}

/// What one leg is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegTask {
    /// Apply this ground reaction force (world, N).
    Force(Vector3<f64>),
    /// Track this foot position and velocity (world).
    Track {
        /// Desired foot position, m.
        p: Vector3<f64>,
        /// Desired foot velocity, m/s.
        v: Vector3<f64>,
    },
}

/// Joint torques (SDK order) for the four legs' tasks, given the stacked world foot Jacobian
/// `jac` (12 × 18, rows 3i.. = SDK foot i), the feet's positions and velocities (world), and
/// the model's gravity torques `gravity` (len 18, model order).
pub fn leg_torques(
    map: &dynamics::MotorMap,
    jac: &DMatrix<f64>,
    feet_p: &[Vector3<f64>],
    feet_v: &[Vector3<f64>],
    gravity: &DVector<f64>,
    tasks: &[LegTask; 4],
    gains: &LegGains,
) -> [f64; NUM_MOTORS] {
    let mut tau = [0.0; NUM_MOTORS];
    for (leg, task) in tasks.iter().enumerate() {
        let (force, grav) = match *task {
            LegTask::Force(f) => (-f, false),
            LegTask::Track { p, v } => {
                let (ep, ev) = (p - feet_p[leg], v - feet_v[leg]);
                (Vector3::from_fn(|k, _| gains.kp[k] * ep[k] + gains.kd[k] * ev[k]), true)
            }
        };
        for j in 0..3 {
            let m = 3 * leg + j;
            let col = map.v_index(m);
            let mut t = (0..3).map(|r| jac[(3 * leg + r, col)] * force[r]).sum::<f64>();
            if grav {
                t += gravity[col];
            }
            tau[m] = t.clamp(-robot::TORQUE_LIMIT, robot::TORQUE_LIMIT);
        }
    }
    tau
}
