//! `hal decode` / `hal encode`: datagrams ↔ JSON, for real packet captures.
//!
//! Floats are printed as the wire's f32 (shortest round-trip form), torques and gains in SI
//! units, and the IMU quaternion in the wire's order (w, x, y, z).

use robot::wire::{KD_SCALE, KP_SCALE, MODE_SERVO, POS_STOP_F, TAU_EST_SCALE, TAU_SCALE, VEL_STOP_F};
use robot::{MOTOR_NAMES, NUM_MOTORS};
use serde::{Deserialize, Serialize};

use crate::mapping::{low_cmd_to_datagram, Saturation};
use crate::wire::remote::{keys, WirelessRemote};
use crate::wire::{DecodeError, LowCmdDatagram, LowStateDatagram, PacketHeader};

/// Why a tool input was refused.
#[derive(Debug, thiserror::Error)]
pub enum ToolError {
    /// Not a valid datagram.
    #[error("not a valid {kind} datagram: {source}")]
    Decode {
        /// "LowState" or "LowCmd".
        kind: &'static str,
        /// What is wrong.
        source: DecodeError,
    },
    /// The JSON does not describe a command.
    #[error("invalid LowCmd JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Wrong number of motors.
    #[error("`motors` must list the 12 joints in SDK order (FR, FL, RR, RL × hip, thigh, calf); got {0}")]
    MotorCount(usize),
}

#[derive(Serialize)]
struct ImuJson {
    quaternion: [f32; 4],
    gyroscope: [f32; 3],
    accelerometer: [f32; 3],
    rpy: [f32; 3],
    temperature: i8,
}

#[derive(Serialize)]
struct MotorStateJson {
    name: &'static str,
    mode: u8,
    q: f32,
    dq: f32,
    ddq: i16,
    tau_est: f64,
    temperature: i8,
}

#[derive(Serialize)]
struct RemoteJson {
    keys: Vec<&'static str>,
    lx: f32,
    rx: f32,
    ry: f32,
    l2: f32,
    ly: f32,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct HeaderJson {
    level_flag: u8,
    comm_version: u16,
    #[serde(rename = "robotID")]
    robot_id: u16,
    #[serde(rename = "SN")]
    sn: u32,
    band_width: u8,
}

impl From<PacketHeader> for HeaderJson {
    fn from(h: PacketHeader) -> Self {
        Self { level_flag: h.level_flag, comm_version: h.comm_version, robot_id: h.robot_id, sn: h.sn, band_width: h.bandwidth }
    }
}

#[derive(Serialize)]
struct StateJson {
    #[serde(flatten)]
    header: HeaderJson,
    tick: u32,
    imu: ImuJson,
    motors: Vec<MotorStateJson>,
    foot_force: [i16; 4],
    foot_force_est_raw: [i16; 4],
    wireless_remote: RemoteJson,
    crc: String,
    crc_ok: bool,
}

fn remote_json(raw: &[u8; 40]) -> RemoteJson {
    let r = WirelessRemote::parse(raw);
    let names = (0..16).filter(|b| r.keys & (1 << b) != 0).map(|b| keys::NAMES[b]).collect();
    RemoteJson { keys: names, lx: r.lx, rx: r.rx, ry: r.ry, l2: r.l2, ly: r.ly }
}

fn crc_fields(bytes: &[u8]) -> (String, bool) {
    let stored = crate::crc::stored_crc(bytes).unwrap_or(0);
    (format!("0x{stored:08X}"), crate::crc::packet_crc(bytes) == Some(stored))
}

/// Decode one LowState datagram to a JSON object (one line). With `ignore_crc`, a CRC mismatch
/// is reported in `crc_ok` instead of refused.
pub fn decode_state(bytes: &[u8], ignore_crc: bool) -> Result<String, ToolError> {
    let err = |source| ToolError::Decode { kind: "LowState", source };
    let d = if ignore_crc { LowStateDatagram::decode_ignoring_crc(bytes) } else { LowStateDatagram::decode(bytes) }.map_err(err)?;
    let (crc, crc_ok) = crc_fields(bytes);
    let motors = d.motors[..NUM_MOTORS]
        .iter()
        .enumerate()
        .map(|(i, m)| MotorStateJson {
            name: MOTOR_NAMES[i],
            mode: m.mode,
            q: m.q,
            dq: m.dq,
            ddq: m.ddq,
            tau_est: m.tau_est as f64 / TAU_EST_SCALE,
            temperature: m.temperature,
        })
        .collect();
    let j = StateJson {
        header: d.header.into(),
        tick: d.tick,
        imu: ImuJson {
            quaternion: d.imu.quaternion_wxyz,
            gyroscope: d.imu.gyroscope,
            accelerometer: d.imu.accelerometer,
            rpy: d.imu.rpy,
            temperature: d.imu.temperature,
        },
        motors,
        foot_force: d.foot_force,
        foot_force_est_raw: d.foot_force_est,
        wireless_remote: remote_json(&d.wireless_remote),
        crc,
        crc_ok,
    };
    Ok(serde_json::to_string(&j)?)
}

/// One joint command in the JSON of `hal encode` (SI units). Missing fields take the passive
/// values: mode 0x0A, q = PosStopF, dq = VelStopF, tau = kp = kd = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotorCmdJson {
    /// Motor mode.
    pub mode: u8,
    /// rad.
    pub q: f64,
    /// rad/s.
    pub dq: f64,
    /// N·m.
    pub tau: f64,
    /// N·m/rad.
    pub kp: f64,
    /// N·m·s/rad.
    pub kd: f64,
}

impl Default for MotorCmdJson {
    fn default() -> Self {
        Self { mode: MODE_SERVO, q: POS_STOP_F as f64, dq: VEL_STOP_F as f64, tau: 0.0, kp: 0.0, kd: 0.0 }
    }
}

/// The JSON of `hal encode` (and of `hal decode --kind cmd`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "camelCase")]
pub struct LowCmdJson {
    /// Defaults to 0xff.
    pub level_flag: u8,
    /// `commVersion`.
    pub comm_version: u16,
    /// `robotID`.
    #[serde(rename = "robotID")]
    pub robot_id: u16,
    /// `SN`.
    #[serde(rename = "SN")]
    pub sn: u32,
    /// `bandWidth`.
    pub band_width: u8,
    /// The 12 joints in SDK order.
    pub motors: Vec<MotorCmdJson>,
    /// Foot LEDs (r, g, b) per leg.
    pub led: [[u8; 3]; 4],
    /// `reserve`.
    pub reserve: u32,
}

impl Default for LowCmdJson {
    fn default() -> Self {
        Self { level_flag: robot::wire::LOWLEVEL, comm_version: 0, robot_id: 0, sn: 0, band_width: 0, motors: Vec::new(), led: [[0; 3]; 4], reserve: 0 }
    }
}

/// Encode a LowCmd given as JSON; returns the datagram and what had to be saturated.
pub fn encode_cmd(json: &str) -> Result<([u8; LowCmdDatagram::LEN], Saturation), ToolError> {
    let j: LowCmdJson = serde_json::from_str(json)?;
    if j.motors.len() != NUM_MOTORS {
        return Err(ToolError::MotorCount(j.motors.len()));
    }
    let mut cmd = msgs::LowCmd::default();
    for (m, s) in cmd.motors.iter_mut().zip(&j.motors) {
        *m = msgs::MotorCmd { q: s.q, dq: s.dq, tau: s.tau, kp: s.kp, kd: s.kd, motor_mode: s.mode, _pad: [0; 7] };
    }
    let mut d = LowCmdDatagram::passive();
    d.header = PacketHeader { level_flag: j.level_flag, comm_version: j.comm_version, robot_id: j.robot_id, sn: j.sn, bandwidth: j.band_width };
    d.led = j.led;
    d.reserve = j.reserve;
    let sat = low_cmd_to_datagram(&cmd, &mut d);
    Ok((d.to_bytes(), sat))
}

/// Decode one LowCmd datagram to the JSON `hal encode` reads (SI units).
pub fn decode_cmd(bytes: &[u8], ignore_crc: bool) -> Result<String, ToolError> {
    let err = |source| ToolError::Decode { kind: "LowCmd", source };
    let d = if ignore_crc { LowCmdDatagram::decode_ignoring_crc(bytes) } else { LowCmdDatagram::decode(bytes) }.map_err(err)?;
    let motors = d.motors[..NUM_MOTORS]
        .iter()
        .map(|m| MotorCmdJson {
            mode: m.mode,
            q: m.q as f64,
            dq: m.dq as f64,
            tau: m.tau as f64 / TAU_SCALE,
            kp: m.kp as f64 / KP_SCALE,
            kd: m.kd as f64 / KD_SCALE,
        })
        .collect();
    let h = d.header;
    let j = LowCmdJson {
        level_flag: h.level_flag,
        comm_version: h.comm_version,
        robot_id: h.robot_id,
        sn: h.sn,
        band_width: h.bandwidth,
        motors,
        led: d.led,
        reserve: d.reserve,
    };
    Ok(serde_json::to_string(&j)?)
}

#[cfg(test)]
#[allow(clippy::field_reassign_with_default)]
mod tests {
    use super::*;

    #[test]
    fn encode_then_decode_cmd_gives_the_quantised_values() {
        let motor = r#"{"q":0.9,"dq":0.0,"tau":1.0,"kp":20.0,"kd":0.5}"#;
        let json = format!(r#"{{"motors":[{}]}}"#, [motor; 12].join(","));
        let (bytes, sat) = encode_cmd(&json).unwrap();
        assert!(!sat.any());
        let back: LowCmdJson = serde_json::from_str(&decode_cmd(&bytes, false).unwrap()).unwrap();
        assert_eq!(back.level_flag, 0xff);
        assert_eq!(back.motors[3], MotorCmdJson { mode: 10, q: 0.9f32 as f64, dq: 0.0, tau: 1.0, kp: 20.0, kd: 0.5 });
    }

    #[test]
    fn encode_refuses_wrong_motor_counts_and_unknown_fields() {
        assert!(matches!(encode_cmd(r#"{"motors":[{}]}"#), Err(ToolError::MotorCount(1))));
        assert!(matches!(encode_cmd(r#"{"motors":[], "bogus": 1}"#), Err(ToolError::Json(_))));
        let over = format!(r#"{{"motors":[{}]}}"#, [r#"{"tau":500}"#; 12].join(","));
        assert_eq!(encode_cmd(&over).unwrap().1.tau, 0x0FFF);
    }

    #[test]
    fn decode_state_names_fields_and_refuses_bad_input() {
        let mut d = LowStateDatagram::default();
        d.tick = 1234;
        d.motors[0].tau_est = 512;
        d.wireless_remote[2] = 0x20;
        let bytes = d.to_bytes();
        let v: serde_json::Value = serde_json::from_str(&decode_state(&bytes, false).unwrap()).unwrap();
        assert_eq!(v["levelFlag"], 255);
        assert_eq!(v["tick"], 1234);
        assert_eq!(v["motors"].as_array().unwrap().len(), 12);
        assert_eq!(v["motors"][0]["tau_est"], 2.0);
        assert_eq!(v["motors"][0]["name"], "FR_hip_joint");
        assert_eq!(v["wireless_remote"]["keys"][0], "L2");
        assert_eq!(v["crc_ok"], true);
        let e = decode_state(&bytes[..700], false).unwrap_err().to_string();
        assert!(e.contains("700") && e.contains("771"), "{e}");
        let mut bad = bytes;
        bad[100] ^= 1;
        assert!(decode_state(&bad, false).unwrap_err().to_string().contains("CRC"));
        let v: serde_json::Value = serde_json::from_str(&decode_state(&bad, true).unwrap()).unwrap();
        assert_eq!(v["crc_ok"], false);
    }
}
