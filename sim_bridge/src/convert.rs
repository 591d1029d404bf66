//! Between the bus's topics and the simulator's types: LowCmd → motor command (as the A1's
//! boards read it), and sensors / true state / scenario events → LowState, GroundTruth,
//! ScenarioEvent.

use msgs::{EstimatedState, LowCmd, LowState, ScenarioEvent, ScenarioEventKind, StateSource};
use robot::wire::{KD_WIRE_MAX, KP_WIRE_MAX, MODE_DAMPING, MODE_SERVO, POS_STOP_F, TAU_WIRE_MAX, VEL_STOP_F};
use robot::{NQ, NUM_LEGS, NUM_MOTORS, NV};
use sim::scenario::FiredEvent;
use sim::{MotorCommand, MotorTarget, SensorReading, SimState};

/// Why a LowCmd that passed `Validate` is still refused (what the motor board could not take).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandRejection {
    /// A gain or torque beyond what the wire format carries.
    #[error("motor {motor}: {field} = {value} is beyond the wire range")]
    OutOfRange {
        /// SDK motor index.
        motor: usize,
        /// Field name.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// A motor mode other than servo (0x0A) or damping (0x00).
    #[error("motor {motor}: unknown motor mode {mode:#04x}")]
    UnknownMode {
        /// SDK motor index.
        motor: usize,
        /// Mode byte.
        mode: u8,
    },
}

/// The command the motor boards apply for `cmd` (already validated by `msgs::Validate`):
/// `POS_STOP_F` as q switches the position loop off (kp ignored), `VEL_STOP_F` as dq the velocity
/// loop (kd ignored); a motor in damping mode gets τ = −`damping_kd`·dq.
pub fn motor_command(cmd: &LowCmd, damping_kd: f64) -> Result<MotorCommand, CommandRejection> {
    let mut out = MotorCommand::ZERO;
    for (i, m) in cmd.motors.iter().enumerate() {
        for (field, value, max) in [("kp", m.kp, KP_WIRE_MAX), ("kd", m.kd, KD_WIRE_MAX), ("tau", m.tau.abs(), TAU_WIRE_MAX)] {
            if value > max {
                return Err(CommandRejection::OutOfRange { motor: i, field, value });
            }
        }
        out.motors[i] = match m.motor_mode {
            MODE_SERVO => {
                let position_off = m.q as f32 == POS_STOP_F;
                let velocity_off = m.dq as f32 == VEL_STOP_F;
                MotorTarget {
                    q: if position_off { 0.0 } else { m.q },
                    dq: if velocity_off { 0.0 } else { m.dq },
                    tau: m.tau,
                    kp: if position_off { 0.0 } else { m.kp },
                    kd: if velocity_off { 0.0 } else { m.kd },
                }
            }
            MODE_DAMPING => MotorTarget { kd: damping_kd, ..MotorTarget::default() },
            mode => return Err(CommandRejection::UnknownMode { motor: i, mode }),
        };
    }
    Ok(out)
}

/// Fills a LowState from the sensors after a tick; `modes` is what each motor board reports
/// (damping while the bridge damps, else the commanded mode).
pub fn fill_low_state(s: &mut LowState, robot_time_ns: u64, r: &SensorReading, modes: &[u8; NUM_MOTORS]) {
    s.robot_time_ns = robot_time_ns;
    for (i, (m, &mode)) in s.motors.iter_mut().zip(modes.iter()).enumerate() {
        m.q = r.joint_q[i];
        m.dq = r.joint_dq[i];
        m.ddq = r.joint_ddq[i];
        m.tau_est = r.tau_est[i];
        m.temperature = 35.0;
        m.motor_mode = mode;
    }
    s.imu.quaternion_xyzw = r.quaternion_xyzw;
    s.imu.gyroscope = r.gyroscope;
    s.imu.accelerometer = r.accelerometer;
    s.foot_force = r.foot_force;
    s.source = StateSource::Simulation as u8;
}

/// Fills the true state in the EstimatedState layout (world linear velocity, body angular,
/// SDK joint order, foot contact points).
#[allow(clippy::too_many_arguments)]
pub fn fill_ground_truth(
    g: &mut EstimatedState,
    robot_time_ns: u64,
    low_state_seq: u64,
    state: &SimState,
    map: &dynamics::MotorMap,
    foot_centres: &[nalgebra::Vector3<f64>; NUM_LEGS],
    foot_radius: f64,
) {
    let mut q = [0.0; NQ];
    let mut v = [0.0; NV];
    q[..7].copy_from_slice(&state.q.as_slice()[..7]);
    q[7..].copy_from_slice(&state.joint_positions(map));
    v[..6].copy_from_slice(&state.v.as_slice()[..6]);
    v[6..].copy_from_slice(&state.joint_velocities(map));
    g.set_from_qv(&q, &v);
    g.robot_time_ns = robot_time_ns;
    g.low_state_seq = low_state_seq;
    for (i, c) in foot_centres.iter().enumerate() {
        g.foot_position_world[i] = [c.x, c.y, c.z - foot_radius];
        g.contact_probability[i] = if state.contact_mask >> i & 1 == 1 { 1.0 } else { 0.0 };
    }
    g.contact_mask = state.contact_mask;
    g.covariance_diagonal = [0.0; msgs::COVARIANCE_DIM];
}

/// Fills a ScenarioEvent.
pub fn fill_event(e: &mut ScenarioEvent, robot_time_ns: u64, fired: &FiredEvent) {
    e.robot_time_ns = robot_time_ns;
    match *fired {
        FiredEvent::Start => e.kind = ScenarioEventKind::Start as u8,
        FiredEvent::Push { delta_v } => {
            e.kind = ScenarioEventKind::Push as u8;
            e.vector = delta_v;
        }
        FiredEvent::MotorBlock { duration_s } => {
            e.kind = ScenarioEventKind::MotorBlock as u8;
            e.duration_s = duration_s;
        }
        FiredEvent::End { success } => {
            e.kind = ScenarioEventKind::End as u8;
            e.value = if success { 1.0 } else { 0.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::MotorCmd;

    fn servo(q: f64, dq: f64, tau: f64, kp: f64, kd: f64) -> MotorCmd {
        MotorCmd { q, dq, tau, kp, kd, motor_mode: MODE_SERVO, _pad: [0; 7] }
    }

    #[test]
    fn the_board_semantics_sentinels_and_damping_mode_are_applied() {
        let mut cmd = LowCmd::default();
        for m in cmd.motors.iter_mut() {
            *m = servo(0.5, 0.1, 1.0, 20.0, 2.0);
        }
        cmd.motors[1] = servo(POS_STOP_F as f64, VEL_STOP_F as f64, 3.0, 20.0, 2.0);
        cmd.motors[2].motor_mode = MODE_DAMPING;
        let c = motor_command(&cmd, 4.0).unwrap();
        assert_eq!(c.motors[0], MotorTarget { q: 0.5, dq: 0.1, tau: 1.0, kp: 20.0, kd: 2.0 });
        assert_eq!(c.motors[1], MotorTarget { q: 0.0, dq: 0.0, tau: 3.0, kp: 0.0, kd: 0.0 });
        assert_eq!(c.motors[2], MotorTarget { kd: 4.0, ..MotorTarget::default() });
    }

    #[test]
    fn commands_the_wire_cannot_carry_are_rejected_naming_the_motor() {
        let mut cmd = LowCmd::default();
        for m in cmd.motors.iter_mut() {
            m.motor_mode = MODE_SERVO;
        }
        cmd.motors[5].kp = 5000.0;
        assert!(matches!(motor_command(&cmd, 3.0), Err(CommandRejection::OutOfRange { motor: 5, field: "kp", .. })));
        cmd.motors[5].kp = 1.0;
        cmd.motors[7].motor_mode = 0x07;
        assert_eq!(motor_command(&cmd, 3.0), Err(CommandRejection::UnknownMode { motor: 7, mode: 7 }));
    }
}
