//! The motor split (paper IV-D): a motor board takes one scalar kp and kd per joint, so the full
//! law u = u_ref + K·δx is split into what the board applies at its own rate and what the tracker
//! adds as feedforward at its rate.
//!
//! With q_des = q_ref,i and dq_des = dq_ref,i, the board applies
//! τᵢ = tauᵢ + kpᵢ·(q_ref,i − qᵢ) + kdᵢ·(dq_ref,i − dqᵢ) = tauᵢ − kpᵢ·δqᵢ − kdᵢ·δdqᵢ.
//! Choosing kpᵢ = −K[i, q_i] and kdᵢ = −K[i, dq_i] (clamped to [0, wire max]) and
//! tauᵢ = uᵢ + kpᵢ·δqᵢ + kdᵢ·δdqᵢ, where uᵢ is the full law at the tracker's sample, makes the board's
//! torque equal the full law at that sample; between samples the joint's own diagonal feedback runs
//! at the board's rate on fresh encoder data, the rest (off-diagonal and base terms) is held.
//! The full-law torque uᵢ is clamped to the joint's limit (`robot::TORQUE_LIMIT`) *before* the
//! split; the feedforward may then exceed that limit (when the PD terms will cancel part of it)
//! and is only kept inside the wire range. Clamping the feedforward instead would change the net
//! torque whenever the joint error is large.

use msgs::MotorCmd;
use robot::wire::MODE_SERVO;
use robot::{NDX, NUM_MOTORS, NV};

/// Column of joint `i`'s position in the gain chart.
pub const fn q_col(i: usize) -> usize {
    6 + i
}

/// Column of joint `i`'s velocity in the gain chart.
pub const fn v_col(i: usize) -> usize {
    NV + 6 + i
}

/// Split `u` (the full law evaluated at δx, SDK order) for a board that will see joint error
/// (δqᵢ, δdqᵢ), using the diagonal of `k` (row-major 12 × 36).
pub fn split(u: &[f64; NUM_MOTORS], k: &[f64], dx: &[f64; NDX], q_ref: &[f64; NUM_MOTORS], dq_ref: &[f64; NUM_MOTORS]) -> [MotorCmd; NUM_MOTORS] {
    std::array::from_fn(|i| {
        let j = split_joint(u[i], k[i * NDX + q_col(i)], k[i * NDX + v_col(i)], dx[q_col(i)], dx[v_col(i)]);
        MotorCmd { q: q_ref[i], dq: dq_ref[i], tau: j.tau, kp: j.kp, kd: j.kd, motor_mode: MODE_SERVO, _pad: [0; 7] }
    })
}

pub use robot::split::{split_joint, JointSplit};

/// The torque a board applies for `cmd` at joint state (q, dq) before its torque limit.
pub fn board_torque(cmd: &MotorCmd, q: f64, dq: f64) -> f64 {
    cmd.tau + cmd.kp * (cmd.q - q) + cmd.kd * (cmd.dq - dq)
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::TORQUE_LIMIT;

    #[test]
    fn split_law_equals_the_full_law_at_the_linearisation_point() {
        // A dense K with stabilising (negative) diagonal joint entries and arbitrary couplings.
        let mut k = vec![0.0; NUM_MOTORS * NDX];
        for i in 0..NUM_MOTORS {
            for j in 0..NDX {
                k[i * NDX + j] = ((i * 7 + j * 3) % 11) as f64 * 0.3 - 1.5;
            }
            k[i * NDX + q_col(i)] = -40.0 - i as f64;
            k[i * NDX + v_col(i)] = -2.0;
        }
        let q_ref: [f64; 12] = std::array::from_fn(|i| 0.1 * i as f64);
        let dq_ref: [f64; 12] = std::array::from_fn(|i| -0.05 * i as f64);
        let u_ref: [f64; 12] = std::array::from_fn(|i| i as f64 - 5.0);
        let dx: [f64; NDX] = std::array::from_fn(|j| 0.01 * ((j % 5) as f64 - 2.0));
        let u: [f64; 12] = std::array::from_fn(|i| u_ref[i] + (0..NDX).map(|j| k[i * NDX + j] * dx[j]).sum::<f64>());
        let cmds = split(&u, &k, &dx, &q_ref, &dq_ref);
        for i in 0..NUM_MOTORS {
            // The board sees q = q_ref + δq and dq = dq_ref + δdq.
            let q = q_ref[i] + dx[q_col(i)];
            let dq = dq_ref[i] + dx[v_col(i)];
            assert!((board_torque(&cmds[i], q, dq) - u[i]).abs() < 1e-9, "motor {i}");
            assert_eq!(cmds[i].kp, 40.0 + i as f64);
            assert_eq!(cmds[i].kd, 2.0);
        }
    }

    #[test]
    fn a_saturated_law_saturates_the_net_torque_not_the_feedforward() {
        let mut k = vec![0.0; NUM_MOTORS * NDX];
        k[q_col(0)] = -100.0;
        // Large joint error: the full law asks for 100 N·m, the board gets the 33.5 N·m limit net.
        let dx: [f64; NDX] = std::array::from_fn(|j| if j == q_col(0) { -1.0 } else { 0.0 });
        let u: [f64; 12] = std::array::from_fn(|i| if i == 0 { 100.0 } else { 0.0 });
        let cmds = split(&u, &k, &dx, &[0.0; 12], &[0.0; 12]);
        assert!((board_torque(&cmds[0], -1.0, 0.0) - TORQUE_LIMIT).abs() < 1e-9);
    }

    #[test]
    fn positive_diagonal_gains_become_zero_board_gains_and_go_to_feedforward() {
        let mut k = vec![0.0; NUM_MOTORS * NDX];
        k[q_col(0)] = 5.0; // destabilising sign: the board cannot take a negative kp
        let dx: [f64; NDX] = std::array::from_fn(|j| if j == q_col(0) { 0.1 } else { 0.0 });
        let u: [f64; 12] = std::array::from_fn(|i| if i == 0 { 0.5 } else { 0.0 });
        let cmds = split(&u, &k, &dx, &[0.0; 12], &[0.0; 12]);
        assert_eq!(cmds[0].kp, 0.0);
        assert!((board_torque(&cmds[0], 0.1, 0.0) - 0.5).abs() < 1e-12);
    }
}
