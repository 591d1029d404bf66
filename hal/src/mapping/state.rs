//! [`LowStateDatagram`] → `msgs::LowState`, and back (the fake robot and tests use the reverse).

use msgs::conventions::{sdk_wxyz_to_xyzw, xyzw_to_sdk_wxyz};
use msgs::{LowState, StateSource};
use robot::wire::TAU_EST_SCALE;
use robot::{NUM_LEGS, NUM_MOTORS};
use serde::{Deserialize, Serialize};

use super::command::{encode_scaled, Saturation};
use crate::wire::LowStateDatagram;

/// Foot force sensor counts → newtons: `force = scale · (counts − offset)`, per leg (FR, FL, RR, RL).
///
/// Unitree gives no unit for `footForce` (a1.md A.9). The defaults (scale 1, offset 0) publish raw
/// counts as "newtons"; calibrate per robot: offset = reading with the foot in the air, scale such
/// that the four stance forces of a robot standing still sum to m·g.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct FootForceCalibration {
    /// N per count.
    pub scale: [f64; NUM_LEGS],
    /// Counts read with no load.
    pub offset: [f64; NUM_LEGS],
}

impl Default for FootForceCalibration {
    fn default() -> Self {
        Self { scale: [1.0; NUM_LEGS], offset: [0.0; NUM_LEGS] }
    }
}

impl FootForceCalibration {
    /// Newtons from counts for leg `leg`.
    pub fn newtons(&self, leg: usize, counts: i16) -> f64 {
        self.scale[leg] * (counts as f64 - self.offset[leg])
    }

    /// Counts from newtons (rounded, saturated to i16) for leg `leg`; a zero scale gives the offset.
    pub fn counts(&self, leg: usize, newtons: f64) -> i16 {
        let c = if self.scale[leg] == 0.0 { self.offset[leg] } else { newtons / self.scale[leg] + self.offset[leg] };
        if c.is_finite() {
            c.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
        } else {
            0
        }
    }
}

/// Fill `out` (everything but the header, which the publisher stamps) from a decoded datagram.
/// `robot_time_ns` is the unwrapped tick ([`super::TickUnwrapper`]) in ns.
pub fn datagram_to_low_state(d: &LowStateDatagram, robot_time_ns: u64, cal: &FootForceCalibration, out: &mut LowState) {
    out.robot_time_ns = robot_time_ns;
    for (m, w) in out.motors.iter_mut().zip(&d.motors[..NUM_MOTORS]) {
        m.q = w.q as f64;
        m.dq = w.dq as f64;
        m.ddq = w.ddq as f64;
        m.tau_est = w.tau_est as f64 / TAU_EST_SCALE;
        m.temperature = w.temperature as f32;
        m.motor_mode = w.mode;
        m._pad = [0; 3];
    }
    let q = d.imu.quaternion_wxyz.map(|v| v as f64);
    out.imu.quaternion_xyzw = sdk_wxyz_to_xyzw(q);
    out.imu.gyroscope = d.imu.gyroscope.map(|v| v as f64);
    out.imu.accelerometer = d.imu.accelerometer.map(|v| v as f64);
    for leg in 0..NUM_LEGS {
        out.foot_force[leg] = cal.newtons(leg, d.foot_force[leg]);
    }
    out.source = StateSource::Hardware as u8;
    out._pad = [0; 7];
}

/// Write a topic state into slots 0..12 of a datagram (what a robot or simulator would send).
/// Other fields of `out` are kept. tauEst saturates like a command torque; the report's `tau`
/// mask names the motors.
pub fn low_state_to_datagram(s: &LowState, tick: u32, cal: &FootForceCalibration, out: &mut LowStateDatagram) -> Saturation {
    let mut sat = Saturation::default();
    for (i, (w, m)) in out.motors.iter_mut().zip(&s.motors).enumerate() {
        w.mode = m.motor_mode;
        w.q = m.q as f32;
        w.dq = m.dq as f32;
        w.ddq = m.ddq.clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        let (tau, clip) = encode_scaled(m.tau_est, TAU_EST_SCALE, false);
        if clip != super::Clip::None {
            sat.tau |= 1 << i;
        }
        w.tau_est = tau;
        w.temperature = m.temperature.clamp(i8::MIN as f32, i8::MAX as f32) as i8;
    }
    out.imu.quaternion_wxyz = xyzw_to_sdk_wxyz(s.imu.quaternion_xyzw).map(|v| v as f32);
    out.imu.gyroscope = s.imu.gyroscope.map(|v| v as f32);
    out.imu.accelerometer = s.imu.accelerometer.map(|v| v as f32);
    for leg in 0..NUM_LEGS {
        out.foot_force[leg] = cal.counts(leg, s.foot_force[leg]);
    }
    out.tick = tick;
    sat
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_fields_scale_and_reorder() {
        let mut d = LowStateDatagram::default();
        d.imu.quaternion_wxyz = [0.5, 0.5, -0.5, 0.5];
        d.imu.accelerometer = [0.0, 0.0, 9.81];
        d.motors[4].q = 0.75;
        d.motors[4].tau_est = -640; // −2.5 N·m
        d.motors[4].ddq = -12;
        d.motors[4].temperature = -3;
        d.motors[4].mode = robot::wire::MODE_SERVO;
        d.motors[12].q = 99.0; // unused slot: never published
        d.foot_force = [100, -5, 0, 32767];
        let cal = FootForceCalibration { scale: [0.5, 1.0, 1.0, 1.0], offset: [10.0, 0.0, 0.0, 0.0] };
        let mut s = LowState::default();
        datagram_to_low_state(&d, 42_000, &cal, &mut s);
        assert_eq!(s.robot_time_ns, 42_000);
        assert_eq!(s.imu.quaternion_xyzw, [0.5, -0.5, 0.5, 0.5]);
        assert_eq!(s.imu.accelerometer[2], 9.81f32 as f64);
        assert_eq!(s.motors[4].q, 0.75);
        assert_eq!(s.motors[4].tau_est, -2.5);
        assert_eq!(s.motors[4].ddq, -12.0);
        assert_eq!(s.motors[4].temperature, -3.0);
        assert_eq!(s.motors[4].motor_mode, 0x0A);
        assert_eq!(s.foot_force, [45.0, -5.0, 0.0, 32767.0]);
        assert_eq!(s.source, StateSource::Hardware as u8);
        // Back to the wire: same counts.
        let mut d2 = LowStateDatagram::default();
        let sat = low_state_to_datagram(&s, 7, &cal, &mut d2);
        assert!(!sat.any());
        assert_eq!(d2.motors[4], d.motors[4]);
        assert_eq!(d2.imu.quaternion_wxyz, d.imu.quaternion_wxyz);
        assert_eq!(d2.foot_force, d.foot_force);
        assert_eq!(d2.tick, 7);
    }
}
