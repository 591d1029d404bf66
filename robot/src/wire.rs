//! Facts of the A1's low-level wire protocol that more than the codec needs (a1.md A.2, A.5, A.8).

/// `levelFlag` of a low-level packet.
pub const LOWLEVEL: u8 = 0xff;
/// Motor mode "servo" (FOC closed loop).
pub const MODE_SERVO: u8 = 0x0A;
/// Motor mode "damping / off" (what PowerProtect writes on a trip).
pub const MODE_DAMPING: u8 = 0x00;

/// Sent as `q`, disables the position loop (f32 bits 0x4EFFD2B9).
pub const POS_STOP_F: f32 = 2.146e9;
/// Sent as `dq`, disables the velocity loop (f32 bits 0x467A0000).
pub const VEL_STOP_F: f32 = 16000.0;

/// Wire scale of a command torque: i16 = trunc(tau · 256).
pub const TAU_SCALE: f64 = 256.0;
/// Wire scale of Kp: i16 = trunc(Kp · 32).
pub const KP_SCALE: f64 = 32.0;
/// Wire scale of Kd: i16 = trunc(Kd · 16).
pub const KD_SCALE: f64 = 16.0;
/// Wire scale of the state's tauEst: value = i16 / 256.
pub const TAU_EST_SCALE: f64 = 256.0;

/// Largest encodable |tau|, N·m (i16::MAX / 256).
pub const TAU_WIRE_MAX: f64 = i16::MAX as f64 / TAU_SCALE;
/// Largest encodable Kp (i16::MAX / 32).
pub const KP_WIRE_MAX: f64 = i16::MAX as f64 / KP_SCALE;
/// Largest encodable Kd (i16::MAX / 16).
pub const KD_WIRE_MAX: f64 = i16::MAX as f64 / KD_SCALE;

/// Power limit of the SDK's PowerProtect at factor 10, W.
pub const POWER_LIMIT_W: f64 = 1000.0;

/// Default local (client) UDP port.
pub const LOCAL_PORT: u16 = 8080;
/// Default robot (motion controller) address for low-level control.
pub const ROBOT_ADDR: &str = "192.168.123.10:8007";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sentinels_have_the_sdk_bit_patterns() {
        assert_eq!(POS_STOP_F.to_bits(), 0x4EFF_D2B9);
        assert_eq!(VEL_STOP_F.to_bits(), 0x467A_0000);
    }

    #[test]
    fn wire_ranges_match_the_i16_encodings() {
        assert!(TAU_WIRE_MAX < 128.0 && TAU_WIRE_MAX > 127.99);
        assert!(KP_WIRE_MAX < 1024.0 && KP_WIRE_MAX > 1023.9);
        assert!(KD_WIRE_MAX < 2048.0 && KD_WIRE_MAX > 2047.9);
        assert!(crate::TORQUE_LIMIT < TAU_WIRE_MAX);
    }
}
