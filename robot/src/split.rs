//! The motor split (paper IV-D) for one joint: a motor board takes one scalar kp and kd per
//! joint, so the full law u = u_ref + K·δx is split into what the board applies at its own rate
//! and a feedforward.
//!
//! With q_des = q_ref and dq_des = dq_ref, the board applies
//! τ = tau + kp·(q_ref − q) + kd·(dq_ref − dq) = tau − kp·δq − kd·δdq. Choosing kp = −K[i, q_i]
//! and kd = −K[i, dq_i] (clamped to [0, wire max]) and tau = u + kp·δq + kd·δdq, where u is the
//! full law at the sample, makes the board's torque equal the full law at that sample; between
//! samples the joint's own diagonal feedback runs at the board's rate on fresh encoder data.
//! The full-law torque is clamped to the joint's limit *before* the split; the feedforward may
//! then exceed that limit (when the PD terms cancel part of it) and is only kept inside the wire
//! range. The one implementation: the tracker builds its `LowCmd` with it, and the planner's
//! rollouts apply it so that they predict what the plant will get.

use crate::limits::TORQUE_LIMIT;
use crate::wire::{KD_WIRE_MAX, KP_WIRE_MAX, TAU_WIRE_MAX};

/// One joint's share of the split: what its board gets besides the targets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSplit {
    /// Feedforward torque, N·m (inside the wire range).
    pub tau: f64,
    /// Position gain, N·m/rad.
    pub kp: f64,
    /// Velocity gain, N·m·s/rad.
    pub kd: f64,
}

/// The split of one joint: `u` the full law at the sample, `k_q`/`k_v` the gain's diagonal
/// entries for this joint's position and velocity, (`dq`, `dv`) the joint's error x ⊖ x_ref.
pub fn split_joint(u: f64, k_q: f64, k_v: f64, dq: f64, dv: f64) -> JointSplit {
    let kp = (-k_q).clamp(0.0, KP_WIRE_MAX);
    let kd = (-k_v).clamp(0.0, KD_WIRE_MAX);
    let tau = u.clamp(-TORQUE_LIMIT, TORQUE_LIMIT) + kp * dq + kd * dv;
    JointSplit { tau: tau.clamp(-TAU_WIRE_MAX, TAU_WIRE_MAX), kp, kd }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_board_torque_equals_the_clamped_law_at_the_sample() {
        let (u, kq, kv, dq, dv) = (12.0, -40.0, -2.0, 0.05, -0.3);
        let s = split_joint(u, kq, kv, dq, dv);
        // The board at the sample: tau − kp·δq − kd·δdq.
        assert!((s.tau - s.kp * dq - s.kd * dv - u).abs() < 1e-12);
        let s = split_joint(100.0, kq, kv, dq, dv);
        assert!((s.tau - s.kp * dq - s.kd * dv - TORQUE_LIMIT).abs() < 1e-12, "law clamped before the split");
        let s = split_joint(u, 5.0, 1.0, dq, dv);
        assert_eq!((s.kp, s.kd), (0.0, 0.0), "destabilising diagonals are not sent to the board");
    }
}
