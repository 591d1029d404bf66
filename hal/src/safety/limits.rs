//! Self-made packets and clamps.

use msgs::LowCmd;
use robot::wire::{MODE_DAMPING, MODE_SERVO, POS_STOP_F, VEL_STOP_F};
use robot::{clamp_joint_position, clamp_torque, NUM_MOTORS, VELOCITY_LIMIT};

use crate::mapping::encode_scaled;
use crate::wire::{LowCmdDatagram, WireMotorCmd};

/// The damping packet: every joint in servo mode with q = PosStopF (position loop off), dq = 0
/// (the velocity loop on, towards rest: dq = VelStopF would switch it off and not damp),
/// Kp = 0, Kd = `kd`, tau = 0. Unused slots stay passive.
pub fn damping_datagram(kd: f64) -> LowCmdDatagram {
    let (kd, _) = encode_scaled(kd, robot::wire::KD_SCALE, true);
    let mut d = LowCmdDatagram::passive();
    for m in &mut d.motors[..NUM_MOTORS] {
        *m = WireMotorCmd { mode: MODE_SERVO, q: POS_STOP_F, dq: 0.0, tau: 0, kp: 0, kd, reserve: [0; 3] };
    }
    d
}

/// What a command datagram asks of the 12 joints (used by the fake robot and the tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandKind {
    /// No torque at all: tau = Kp = Kd = 0 on every joint.
    Passive,
    /// Pure damping: Kp = 0, tau = 0, dq = 0, Kd > 0 on every joint.
    Damping,
    /// Anything else.
    Active,
}

/// Classify a command datagram's 12 joints.
pub fn classify(d: &LowCmdDatagram) -> CommandKind {
    let joints = &d.motors[..NUM_MOTORS];
    if joints.iter().all(|m| m.tau == 0 && m.kp == 0 && m.kd == 0) {
        CommandKind::Passive
    } else if joints.iter().all(|m| m.tau == 0 && m.kp == 0 && m.kd > 0 && m.dq == 0.0 && m.mode == MODE_SERVO) {
        CommandKind::Damping
    } else {
        CommandKind::Active
    }
}

/// Bit masks (bit i = motor i) of the fields the limits changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimitReport {
    /// q outside the joint range (clamped).
    pub position: u16,
    /// |dq| above the velocity limit (clamped).
    pub velocity: u16,
    /// |tau| above the torque limit (clamped).
    pub torque: u16,
    /// Unknown motor mode (replaced by MODE_DAMPING).
    pub mode: u16,
}

impl LimitReport {
    /// Whether any field was changed.
    pub fn any(&self) -> bool {
        (self.position | self.velocity | self.torque | self.mode) != 0
    }
}

/// Clamp a stack command in place to the robot's limits: q to the joint range (the PosStopF
/// sentinel passes, it switches the position loop off), dq to ±VELOCITY_LIMIT (VelStopF passes),
/// tau to ±TORQUE_LIMIT; a mode other than servo/damping becomes damping.
pub fn apply_limits(cmd: &mut LowCmd) -> LimitReport {
    let mut r = LimitReport::default();
    for (i, m) in cmd.motors.iter_mut().enumerate() {
        let bit = 1u16 << i;
        if m.q as f32 != POS_STOP_F {
            let q = clamp_joint_position(i, m.q);
            if q != m.q {
                r.position |= bit;
                m.q = q;
            }
        }
        if m.dq as f32 != VEL_STOP_F {
            let dq = m.dq.clamp(-VELOCITY_LIMIT, VELOCITY_LIMIT);
            if dq != m.dq {
                r.velocity |= bit;
                m.dq = dq;
            }
        }
        let tau = clamp_torque(m.tau);
        if tau != m.tau {
            r.torque |= bit;
            m.tau = tau;
        }
        if m.motor_mode != MODE_SERVO && m.motor_mode != MODE_DAMPING {
            r.mode |= bit;
            m.motor_mode = MODE_DAMPING;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::{CALF_RANGE, TORQUE_LIMIT};

    #[test]
    fn damping_packet_has_the_documented_fields() {
        let d = damping_datagram(3.0);
        for m in &d.motors[..NUM_MOTORS] {
            assert_eq!(*m, WireMotorCmd { mode: 0x0A, q: POS_STOP_F, dq: 0.0, tau: 0, kp: 0, kd: 48, reserve: [0; 3] });
        }
        assert_eq!(d.motors[15], WireMotorCmd::PASSIVE);
        assert_eq!(classify(&d), CommandKind::Damping);
        assert_eq!(classify(&LowCmdDatagram::passive()), CommandKind::Passive);
        let mut a = d;
        a.motors[3].kp = 1;
        assert_eq!(classify(&a), CommandKind::Active);
    }

    #[test]
    fn limits_clamp_and_report_but_let_sentinels_through() {
        let mut cmd = LowCmd::default();
        for m in &mut cmd.motors {
            m.motor_mode = MODE_SERVO;
            m.q = POS_STOP_F as f64;
            m.dq = VEL_STOP_F as f64;
        }
        cmd.motors[2].q = 0.0; // calf above its upper bound
        cmd.motors[4].dq = -50.0;
        cmd.motors[6].tau = 80.0;
        cmd.motors[9].motor_mode = 0x08;
        let r = apply_limits(&mut cmd);
        assert_eq!(r, LimitReport { position: 1 << 2, velocity: 1 << 4, torque: 1 << 6, mode: 1 << 9 });
        assert_eq!(cmd.motors[2].q, CALF_RANGE.1);
        assert_eq!(cmd.motors[4].dq, -VELOCITY_LIMIT);
        assert_eq!(cmd.motors[6].tau, TORQUE_LIMIT);
        assert_eq!(cmd.motors[9].motor_mode, MODE_DAMPING);
        assert_eq!(cmd.motors[0].q as f32, POS_STOP_F);
        assert_eq!(cmd.motors[0].dq as f32, VEL_STOP_F);
    }
}
