//! The 771-byte low-level state datagram (a1.md A.5, "LowState on the wire").
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 10 | [`PacketHeader`] |
//! | 10 | 53 | IMU: quaternion (w, x, y, z), gyroscope, accelerometer, rpy (13 f32), temperature i8 |
//! | 63 + 32·i | 32 | motor i = 0..19: mode u8, q f32, dq f32, ddq i16, tauEst i16 (/256), q_raw f32, dq_raw f32, ddq_raw i16, temperature i8, reserve 2×u32 |
//! | 703 | 8 | footForce[4] i16 (FR, FL, RR, RL) |
//! | 711 | 8 | footForceEst slot (the SDK does not copy it) |
//! | 719 | 4 | tick u32, µs |
//! | 723 | 40 | wirelessRemote |
//! | 763 | 4 | reserve (bytes 764–766 are outside the CRC) |
//! | 767 | 4 | CRC over bytes 0..764 |

use robot::NUM_MOTOR_SLOTS;

use super::bytes::{Put, Take};
use super::{check, DecodeError, PacketHeader};

/// The IMU block, wire values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WireImu {
    /// Orientation as the SDK sends it: (w, x, y, z).
    pub quaternion_wxyz: [f32; 4],
    /// Angular velocity, rad/s, IMU frame.
    pub gyroscope: [f32; 3],
    /// Specific force, m/s², IMU frame (+9.81 z at rest).
    pub accelerometer: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub rpy: [f32; 3],
    /// IMU temperature, °C.
    pub temperature: i8,
}

impl WireImu {
    /// Size on the wire.
    pub const LEN: usize = 53;

    fn put(&self, p: &mut Put<'_>) {
        for v in self.quaternion_wxyz.iter().chain(&self.gyroscope).chain(&self.accelerometer).chain(&self.rpy) {
            p.f32(*v);
        }
        p.i8(self.temperature);
    }

    fn take(t: &mut Take<'_>) -> Self {
        Self {
            quaternion_wxyz: [t.f32(), t.f32(), t.f32(), t.f32()],
            gyroscope: [t.f32(), t.f32(), t.f32()],
            accelerometer: [t.f32(), t.f32(), t.f32()],
            rpy: [t.f32(), t.f32(), t.f32()],
            temperature: t.i8(),
        }
    }
}

/// One motor's state, wire values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WireMotorState {
    /// Motor mode.
    pub mode: u8,
    /// Position, rad.
    pub q: f32,
    /// Velocity, rad/s.
    pub dq: f32,
    /// Acceleration, rad/s², as an unscaled integer.
    pub ddq: i16,
    /// Estimated torque in 1/256 N·m.
    pub tau_est: i16,
    /// `q_raw`.
    pub q_raw: f32,
    /// `dq_raw`.
    pub dq_raw: f32,
    /// `ddq_raw`, unscaled.
    pub ddq_raw: i16,
    /// Motor temperature, °C.
    pub temperature: i8,
    /// `reserve[2]`.
    pub reserve: [u32; 2],
}

impl WireMotorState {
    /// Size on the wire.
    pub const LEN: usize = 32;

    fn put(&self, p: &mut Put<'_>) {
        p.u8(self.mode);
        p.f32(self.q);
        p.f32(self.dq);
        p.i16(self.ddq);
        p.i16(self.tau_est);
        p.f32(self.q_raw);
        p.f32(self.dq_raw);
        p.i16(self.ddq_raw);
        p.i8(self.temperature);
        p.u32(self.reserve[0]);
        p.u32(self.reserve[1]);
    }

    fn take(t: &mut Take<'_>) -> Self {
        Self {
            mode: t.u8(),
            q: t.f32(),
            dq: t.f32(),
            ddq: t.i16(),
            tau_est: t.i16(),
            q_raw: t.f32(),
            dq_raw: t.f32(),
            ddq_raw: t.i16(),
            temperature: t.i8(),
            reserve: [t.u32(), t.u32()],
        }
    }
}

/// The low-level state datagram, wire values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowStateDatagram {
    /// Bytes 0..10.
    pub header: PacketHeader,
    /// IMU block.
    pub imu: WireImu,
    /// All 20 motor slots in SDK order; only 0..12 are joints.
    pub motors: [WireMotorState; NUM_MOTOR_SLOTS],
    /// Foot force sensor counts, FR, FL, RR, RL.
    pub foot_force: [i16; 4],
    /// The 8 bytes after `footForce` (presumably `footForceEst`; the SDK ignores them), raw.
    pub foot_force_est: [i16; 4],
    /// Motion-controller time, µs, wrapping at 2³².
    pub tick: u32,
    /// Raw `wirelessRemote` bytes ([`super::remote::WirelessRemote`] parses them).
    pub wireless_remote: [u8; 40],
    /// `reserve`; its upper three bytes (764–766) are not covered by the CRC.
    pub reserve: u32,
}

impl Default for LowStateDatagram {
    fn default() -> Self {
        Self {
            header: PacketHeader::LOW_LEVEL,
            imu: WireImu::default(),
            motors: [WireMotorState::default(); NUM_MOTOR_SLOTS],
            foot_force: [0; 4],
            foot_force_est: [0; 4],
            tick: 0,
            wireless_remote: [0; 40],
            reserve: 0,
        }
    }
}

impl LowStateDatagram {
    /// Datagram length, bytes.
    pub const LEN: usize = 771;
    /// Offset of the IMU block.
    pub const IMU_OFFSET: usize = 10;
    /// Offset of motor slot 0.
    pub const MOTORS_OFFSET: usize = 63;
    /// Offset of `footForce`.
    pub const FOOT_FORCE_OFFSET: usize = 703;
    /// Offset of `tick`.
    pub const TICK_OFFSET: usize = 719;
    /// Offset of `wirelessRemote`.
    pub const REMOTE_OFFSET: usize = 723;
    /// Offset of `reserve`.
    pub const RESERVE_OFFSET: usize = 763;
    /// Offset of the CRC.
    pub const CRC_OFFSET: usize = 767;

    /// Write the datagram, CRC included, into `out`. Allocates nothing.
    pub fn encode(&self, out: &mut [u8; Self::LEN]) {
        let mut p = Put::new(out);
        self.header.put(&mut p);
        self.imu.put(&mut p);
        for m in &self.motors {
            m.put(&mut p);
        }
        for f in self.foot_force.iter().chain(&self.foot_force_est) {
            p.i16(*f);
        }
        p.u32(self.tick);
        p.bytes(&self.wireless_remote);
        p.u32(self.reserve);
        debug_assert_eq!(p.at, Self::CRC_OFFSET);
        crate::crc::seal(out);
    }

    /// The encoded datagram.
    pub fn to_bytes(&self) -> [u8; Self::LEN] {
        let mut out = [0u8; Self::LEN];
        self.encode(&mut out);
        out
    }

    /// Decode a received buffer: exactly [`Self::LEN`] bytes with a matching CRC.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        check::<{ Self::LEN }>(bytes, true).map(Self::parse)
    }

    /// Decode without checking the CRC (length still checked), to inspect a damaged capture.
    pub fn decode_ignoring_crc(bytes: &[u8]) -> Result<Self, DecodeError> {
        check::<{ Self::LEN }>(bytes, false).map(Self::parse)
    }

    fn parse(bytes: &[u8; Self::LEN]) -> Self {
        let mut t = Take::new(bytes);
        let header = PacketHeader::take(&mut t);
        let imu = WireImu::take(&mut t);
        let motors = core::array::from_fn(|_| WireMotorState::take(&mut t));
        let foot_force = [t.i16(), t.i16(), t.i16(), t.i16()];
        let foot_force_est = [t.i16(), t.i16(), t.i16(), t.i16()];
        let tick = t.u32();
        let wireless_remote = t.array::<40>();
        let reserve = t.u32();
        debug_assert_eq!(t.at, Self::CRC_OFFSET);
        Self { header, imu, motors, foot_force, foot_force_est, tick, wireless_remote, reserve }
    }
}
