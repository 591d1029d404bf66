//! `msgs::LowCmd` → [`LowCmdDatagram`] with saturation reports, and back (for tools and tests).

use msgs::{LowCmd, MotorCmd};
use robot::wire::{KD_SCALE, KP_SCALE, POS_STOP_F, TAU_SCALE};
use robot::NUM_MOTORS;

use crate::wire::{LowCmdDatagram, WireMotorCmd};

/// What [`encode_scaled`] had to do to fit a value into an i16 count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clip {
    /// It fit: `trunc(value · scale)`.
    None,
    /// Too large (or too negative): saturated to ±i16::MAX.
    Range,
    /// Negative where only ≥ 0 is allowed (a gain): set to 0.
    Negative,
    /// NaN or infinite: set to 0.
    NonFinite,
}

/// `trunc(value · scale)` as i16, as the SDK's `cvttss2si` does, but saturating instead of
/// wrapping. The range is symmetric, ±32767 counts (so −128 N·m·256 = −32768 is also reported).
/// With `non_negative`, negative values become 0 and are reported.
pub fn encode_scaled(value: f64, scale: f64, non_negative: bool) -> (i16, Clip) {
    if !value.is_finite() {
        return (0, Clip::NonFinite);
    }
    if non_negative && value < 0.0 {
        return (0, Clip::Negative);
    }
    let counts = (value * scale).trunc();
    if counts > i16::MAX as f64 {
        (i16::MAX, Clip::Range)
    } else if counts < -(i16::MAX as f64) {
        (-i16::MAX, Clip::Range)
    } else {
        (counts as i16, Clip::None)
    }
}

/// Per-field bit masks (bit i = motor i) of the values that did not fit the wire encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Saturation {
    /// |tau| ≥ 128 N·m.
    pub tau: u16,
    /// Kp ≥ 1024 or negative.
    pub kp: u16,
    /// Kd ≥ 2048 or negative.
    pub kd: u16,
    /// Any field NaN/infinite (q, dq, tau, kp or kd); the motor gets q = PosStopF, dq = 0 and a
    /// zeroed field in its place.
    pub non_finite: u16,
}

impl Saturation {
    /// Whether anything was saturated.
    pub fn any(&self) -> bool {
        (self.tau | self.kp | self.kd | self.non_finite) != 0
    }

    /// Number of (motor, field) values saturated.
    pub fn count(&self) -> u32 {
        self.tau.count_ones() + self.kp.count_ones() + self.kd.count_ones() + self.non_finite.count_ones()
    }
}

fn encode_motor(cmd: &MotorCmd, bit: u16, sat: &mut Saturation) -> WireMotorCmd {
    let mut mark = |c: Clip, field: &mut u16| match c {
        Clip::None => {}
        Clip::NonFinite => sat.non_finite |= bit,
        Clip::Range | Clip::Negative => *field |= bit,
    };
    let (tau, c) = encode_scaled(cmd.tau, TAU_SCALE, false);
    mark(c, &mut sat.tau);
    let (kp, c) = encode_scaled(cmd.kp, KP_SCALE, true);
    mark(c, &mut sat.kp);
    let (kd, c) = encode_scaled(cmd.kd, KD_SCALE, true);
    mark(c, &mut sat.kd);
    let (q, dq) = (cmd.q as f32, cmd.dq as f32);
    let (q, dq) = if q.is_finite() && dq.is_finite() {
        (q, dq)
    } else {
        sat.non_finite |= bit;
        (POS_STOP_F, 0.0)
    };
    WireMotorCmd { mode: cmd.motor_mode, q, dq, tau, kp, kd, reserve: [0; 3] }
}

/// Encode the 12 joint commands of `cmd` into slots 0..12 of `out`; header, slots 12..20, LEDs
/// and reserve keep what `out` holds (start from [`LowCmdDatagram::passive`]).
pub fn low_cmd_to_datagram(cmd: &LowCmd, out: &mut LowCmdDatagram) -> Saturation {
    let mut sat = Saturation::default();
    for i in 0..NUM_MOTORS {
        out.motors[i] = encode_motor(&cmd.motors[i], 1 << i, &mut sat);
    }
    sat
}

/// The joint commands a datagram carries, in SI units (header fields left at zero).
pub fn datagram_to_low_cmd(d: &LowCmdDatagram) -> LowCmd {
    let mut cmd = LowCmd::default();
    for (m, w) in cmd.motors.iter_mut().zip(&d.motors) {
        m.motor_mode = w.mode;
        m.q = w.q as f64;
        m.dq = w.dq as f64;
        m.tau = w.tau as f64 / TAU_SCALE;
        m.kp = w.kp as f64 / KP_SCALE;
        m.kd = w.kd as f64 / KD_SCALE;
    }
    cmd
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::wire::{KD_WIRE_MAX, KP_WIRE_MAX, MODE_SERVO, TAU_WIRE_MAX};

    #[test]
    fn truncates_toward_zero_like_cvttss2si() {
        assert_eq!(encode_scaled(1.0 / 256.0 * 3.9, 256.0, false), (3, Clip::None));
        assert_eq!(encode_scaled(-1.0 / 256.0 * 3.9, 256.0, false), (-3, Clip::None));
        assert_eq!(encode_scaled(127.99, 256.0, false), (32765, Clip::None));
    }

    #[test]
    fn saturates_instead_of_wrapping() {
        // 128 N·m · 256 = 32768 would wrap to −32768 in a plain cast of an i32 to i16.
        assert_eq!(encode_scaled(128.0, TAU_SCALE, false), (i16::MAX, Clip::Range));
        assert_eq!(encode_scaled(-200.0, TAU_SCALE, false), (-i16::MAX, Clip::Range));
        assert_eq!(encode_scaled(1024.0, KP_SCALE, true), (i16::MAX, Clip::Range));
        assert_eq!(encode_scaled(2048.0, KD_SCALE, true), (i16::MAX, Clip::Range));
        assert_eq!(encode_scaled(KP_WIRE_MAX, KP_SCALE, true), (i16::MAX, Clip::None));
        assert_eq!(encode_scaled(-0.5, KP_SCALE, true), (0, Clip::Negative));
        assert_eq!(encode_scaled(f64::NAN, KD_SCALE, true), (0, Clip::NonFinite));
        assert_eq!(encode_scaled(f64::INFINITY, TAU_SCALE, false), (0, Clip::NonFinite));
    }

    #[test]
    fn low_cmd_maps_motor_by_motor_and_reports_each_saturated_field() {
        let mut cmd = LowCmd::default();
        for (i, m) in cmd.motors.iter_mut().enumerate() {
            *m = MotorCmd { q: 0.1 * i as f64, dq: -0.5, tau: 1.5, kp: 20.0, kd: 0.75, motor_mode: MODE_SERVO, _pad: [0; 7] };
        }
        cmd.motors[2].tau = 300.0;
        cmd.motors[5].kp = -1.0;
        cmd.motors[7].kd = 5000.0;
        cmd.motors[11].q = f64::NAN;
        let mut d = LowCmdDatagram::passive();
        let sat = low_cmd_to_datagram(&cmd, &mut d);
        assert_eq!(sat, Saturation { tau: 1 << 2, kp: 1 << 5, kd: 1 << 7, non_finite: 1 << 11 });
        assert_eq!(sat.count(), 4);
        assert_eq!(d.motors[0], WireMotorCmd { mode: MODE_SERVO, q: 0.0, dq: -0.5, tau: 384, kp: 640, kd: 12, reserve: [0; 3] });
        assert_eq!(d.motors[2].tau, i16::MAX);
        assert_eq!(d.motors[5].kp, 0);
        assert_eq!(d.motors[7].kd, i16::MAX);
        assert_eq!((d.motors[11].q, d.motors[11].dq), (POS_STOP_F, 0.0));
        // Unused slots stay passive.
        assert_eq!(d.motors[12], WireMotorCmd::PASSIVE);
        let back = datagram_to_low_cmd(&d);
        assert!((back.motors[0].tau - 1.5).abs() < 1.0 / 256.0);
        assert!((back.motors[2].tau - TAU_WIRE_MAX).abs() < 1e-12);
        assert!((back.motors[7].kd - KD_WIRE_MAX).abs() < 1e-12);
    }
}
