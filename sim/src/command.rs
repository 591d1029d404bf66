//! Motor commands as the A1's motor boards take them, and their sanitisation.
//!
//! A command per motor (SDK order) asks for τ = tau + kp (q − q_meas) + kd (dq − dq_meas). Pure
//! torque control is kp = kd = 0; a PD target is any kp, kd ≥ 0. A motor whose command holds a
//! NaN, an infinity, a negative gain or a gain beyond the wire range is not driven for that step (zero torque) and the step
//! report says which: a bad command never reaches the state.

use robot::NUM_MOTORS;

/// One motor's command (joint side, SI units).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorTarget {
    /// Desired position, rad.
    pub q: f64,
    /// Desired velocity, rad/s.
    pub dq: f64,
    /// Feed-forward torque, N·m.
    pub tau: f64,
    /// Position gain, N·m/rad (≥ 0).
    pub kp: f64,
    /// Velocity gain, N·m·s/rad (≥ 0).
    pub kd: f64,
}

impl MotorTarget {
    /// Whether the board would accept it: every field finite, gains non-negative and within what
    /// the wire format carries ([`robot::wire::KP_WIRE_MAX`], [`robot::wire::KD_WIRE_MAX`]).
    #[inline]
    pub fn is_valid(&self) -> bool {
        let finite = (self.q * 0.0 + self.dq * 0.0 + self.tau * 0.0 + self.kp * 0.0 + self.kd * 0.0).is_finite();
        finite && (0.0..=robot::wire::KP_WIRE_MAX).contains(&self.kp) && (0.0..=robot::wire::KD_WIRE_MAX).contains(&self.kd)
    }
}

/// Commands for the 12 motors in SDK order (FR, FL, RR, RL × hip, thigh, calf).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCommand {
    /// Per motor, SDK order.
    pub motors: [MotorTarget; NUM_MOTORS],
}

impl MotorCommand {
    /// No torque on any motor (what a blocked or unpowered robot gets).
    pub const ZERO: MotorCommand = MotorCommand { motors: [MotorTarget { q: 0.0, dq: 0.0, tau: 0.0, kp: 0.0, kd: 0.0 }; NUM_MOTORS] };

    /// Pure torques (SDK order), N·m.
    pub fn torques(tau: &[f64; NUM_MOTORS]) -> Self {
        let mut c = Self::ZERO;
        for (m, &t) in c.motors.iter_mut().zip(tau) {
            m.tau = t;
        }
        c
    }

    /// A PD hold of `q` (SDK order) with per-leg gains `[hip, thigh, calf]`.
    pub fn pd_hold(q: &[f64; NUM_MOTORS], kp: [f64; 3], kd: [f64; 3]) -> Self {
        let mut c = Self::ZERO;
        for (i, m) in c.motors.iter_mut().enumerate() {
            *m = MotorTarget { q: q[i], dq: 0.0, tau: 0.0, kp: kp[i % 3], kd: kd[i % 3] };
        }
        c
    }

    /// The motor board's damping mode: τ = −kd·dq on every joint.
    pub fn damping(kd: f64) -> Self {
        let mut c = Self::ZERO;
        for m in c.motors.iter_mut() {
            m.kd = kd;
        }
        c
    }

    /// Bit i set: motor i's command is invalid (see [`MotorTarget::is_valid`]).
    pub fn invalid_mask(&self) -> u16 {
        self.motors.iter().enumerate().fold(0, |m, (i, t)| if t.is_valid() { m } else { m | 1 << i })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_inf_and_negative_gains_are_flagged_per_motor() {
        let mut c = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
        assert_eq!(c.invalid_mask(), 0);
        c.motors[3].q = f64::NAN;
        c.motors[5].tau = f64::INFINITY;
        c.motors[11].kd = -1.0;
        assert_eq!(c.invalid_mask(), (1 << 3) | (1 << 5) | (1 << 11));
    }
}
