//! One tick of a centroidal controller as a `Trajectory` for the tracker.
//!
//! The tracker applies, per knot (zero-order hold), u = u_k + K_k·(x ⊖ x_k) and gives the
//! diagonal joint entries of K to the motor boards (`robot::split`). The controller's command at
//! the estimate is τᵢ = tauᵢ + kdᵢ·(0 − dqᵢ) (torques plus the boards' joint damping), or in the
//! stand fallback a joint PD on the stand pose. The encoding, per leg:
//!
//! - **stance** (force f planned): joint state = the estimate's (q, dq), u = tau − kd·dq with
//!   tau = −J_legᵀf, K = −kd on the joint's velocity column only. Then u + K·(x ⊖ x_k) =
//!   tau − kd·dq for every dq: the same law, the same board damping.
//! - **swing** (foot target p*, v* of the swing trajectory): joint targets q* = q + J⁺(p* − p),
//!   dq* = J⁺v* (damped least squares, one Newton step: the target is at most centimetres away),
//!   and K = the diagonal of the Cartesian law's joint stiffness and damping, −(JᵀK_pJ)ᵢᵢ on the
//!   position column and −((JᵀK_dJ)ᵢᵢ + kd) on the velocity column. u of knot 0 absorbs the rest
//!   of the law at the estimate, u₀ = τ(x̂) − K₀·(x̂ ⊖ x₀), so knot 0 reproduces the controller's
//!   torque at the estimate exactly; later knots hold u_k = the law at the knot's own target state
//!   (the foot's target moved on by v*·kΔ), with this tick's Jacobian and gravity.
//! - **stand fallback**: q = stand pose, dq = 0, u = 0, K = −(kp, kd) on the diagonal: the board
//!   gets exactly the fallback's PD.
//!
//! The base part of every knot is the estimate's (the gains have no base columns, so it carries no
//! command); every knot's contact mask is this tick's stance set, the GRF the planned forces. No
//! transition records: the tracker follows by time. Later knots exist for ticks the tracker answers
//! before the next plan arrives (a missed or late solve): the roles of the legs are held, so they
//! are only good for a few ms.

use centroidal::legs::LegTask;
use centroidal::{Command, Locomotion};
use dynamics::chart::{QSdk, VSdk};
use msgs::{Knot, GAIN_LEN};
use nalgebra::{Matrix3, Vector3};
use robot::{NDX, NUM_LEGS, NUM_MOTORS, NV, TORQUE_LIMIT};

/// Column of SDK joint `i`'s position in the gain chart.
const fn q_col(i: usize) -> usize {
    6 + i
}

/// Column of SDK joint `i`'s velocity in the gain chart.
const fn v_col(i: usize) -> usize {
    NV + 6 + i
}

/// Regularisation of the swing leg's pseudo-inverse, m: keeps the target finite near a
/// stretched leg, negligible (1e-6 relative) for the A1's bent legs.
const PINV_DAMPING_M: f64 = 1e-3;

/// The leg-`l` block of the world foot Jacobian (3 × 3, columns = the leg's SDK motors).
fn leg_jacobian(loco: &Locomotion, l: usize) -> Matrix3<f64> {
    let (jac, _, _, _) = loco.kinematics();
    let map = loco.motor_map();
    Matrix3::from_fn(|r, j| jac[(3 * l + r, map.v_index(3 * l + j))])
}

/// Fill `knots` (their count and spacing `dt_s` chosen by the caller) with the encoding of this
/// tick: `cmd` is what `loco.step` returned at the estimate (q, v) (topic layout, SDK joints).
/// Allocation-free.
pub fn fill_knots(knots: &mut [Knot], loco: &Locomotion, cmd: &Command, q: &QSdk, v: &VSdk, dt_s: f64) {
    let mut base = Knot::default();
    base.q[..7].copy_from_slice(&q[..7]);
    base.v[..6].copy_from_slice(&v[..6]);
    base.k = [0.0; GAIN_LEN];
    if cmd.fallback {
        for kn in knots.iter_mut() {
            *kn = base;
            for i in 0..NUM_MOTORS {
                kn.q[7 + i] = cmd.q[i];
                kn.v[6 + i] = cmd.dq[i];
                kn.u[i] = cmd.tau[i];
                kn.k[i * NDX + q_col(i)] = -cmd.kp[i];
                kn.k[i * NDX + v_col(i)] = -cmd.kd[i];
            }
            kn.contact_mask = 0b1111;
        }
        return;
    }
    let gains = &loco.s.legs;
    let (kp_c, kd_c) = (Matrix3::from_diagonal(&Vector3::from(gains.kp)), Matrix3::from_diagonal(&Vector3::from(gains.kd)));
    let (_, feet_p, _, gravity) = loco.kinematics();
    let map = loco.motor_map();
    for kn in knots.iter_mut() {
        *kn = base;
        kn.contact_mask = loco.stance;
        for l in 0..NUM_LEGS {
            if loco.stance >> l & 1 == 1 {
                kn.grf[l] = loco.forces[l].into();
            }
        }
    }
    for l in 0..NUM_LEGS {
        let motors = 3 * l..3 * l + 3;
        match loco.tasks[l] {
            LegTask::Force(_) => {
                for i in motors {
                    let kd = cmd.kd[i];
                    for kn in knots.iter_mut() {
                        kn.q[7 + i] = q[7 + i];
                        kn.v[6 + i] = v[6 + i];
                        kn.u[i] = cmd.tau[i] - kd * v[6 + i];
                        kn.k[i * NDX + v_col(i)] = -kd;
                    }
                }
            }
            LegTask::Track { p: p_target, v: v_target } => {
                let j = leg_jacobian(loco, l);
                let jt = j.transpose();
                let pinv = (jt * j + Matrix3::identity() * PINV_DAMPING_M * PINV_DAMPING_M).try_inverse().map(|m| m * jt).unwrap_or_else(Matrix3::zeros);
                let (stiff, damp) = (jt * kp_c * j, jt * kd_c * j);
                let q_leg = Vector3::new(q[7 + 3 * l], q[8 + 3 * l], q[9 + 3 * l]);
                let dq_leg = Vector3::new(v[6 + 3 * l], v[7 + 3 * l], v[8 + 3 * l]);
                let dq_star = pinv * v_target;
                for (k, kn) in knots.iter_mut().enumerate() {
                    let p_k = p_target + v_target * (k as f64 * dt_s);
                    let q_star = q_leg + pinv * (p_k - feet_p[l]);
                    // The Cartesian law at the knot's own target state (linearised kinematics).
                    let e_p = p_k - (feet_p[l] + j * (q_star - q_leg));
                    let e_v = v_target - j * dq_star;
                    let tau_k = jt * (kp_c * e_p + kd_c * e_v);
                    for (a, i) in motors.clone().enumerate() {
                        let (kq, kv) = (stiff[(a, a)], damp[(a, a)] + cmd.kd[i]);
                        kn.q[7 + i] = q_star[a];
                        kn.v[6 + i] = dq_star[a];
                        kn.k[i * NDX + q_col(i)] = -kq;
                        kn.k[i * NDX + v_col(i)] = -kv;
                        kn.u[i] = if k == 0 {
                            // Knot 0: the controller's own torque at the estimate, less what the
                            // diagonal gains add there (u₀ + K₀·(x̂ ⊖ x₀) = τ(x̂)).
                            cmd.tau[i] - cmd.kd[i] * dq_leg[a] + kq * (q_leg[a] - q_star[a]) + kv * (dq_leg[a] - dq_star[a])
                        } else {
                            (tau_k[a] + gravity[map.v_index(i)]).clamp(-TORQUE_LIMIT, TORQUE_LIMIT) - cmd.kd[i] * dq_star[a]
                        };
                    }
                }
            }
        }
    }
}
