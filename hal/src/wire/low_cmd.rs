//! The 610-byte low-level command datagram (a1.md A.5, "LowCmd on the wire").
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 10 | [`PacketHeader`] |
//! | 10 + 27·i | 27 | motor i = 0..19: mode u8, q f32, dq f32, tau i16 (·256), Kp i16 (·32), Kd i16 (·16), reserve 3×u32 |
//! | 550 | 12 | led[4]: r, g, b |
//! | 562 | 40 | wirelessRemote |
//! | 602 | 4 | reserve (bytes 604–605 are outside the CRC) |
//! | 606 | 4 | CRC over bytes 0..604 |

use robot::wire::{MODE_SERVO, POS_STOP_F, VEL_STOP_F};
use robot::NUM_MOTOR_SLOTS;

use super::bytes::{Put, Take};
use super::{check, DecodeError, PacketHeader};

/// One motor's command as encoded on the wire: torque and gains are raw i16 counts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WireMotorCmd {
    /// Motor mode (`robot::wire::MODE_SERVO` or `MODE_DAMPING`).
    pub mode: u8,
    /// Target position, rad (or `POS_STOP_F`).
    pub q: f32,
    /// Target velocity, rad/s (or `VEL_STOP_F`).
    pub dq: f32,
    /// Feed-forward torque in 1/256 N·m.
    pub tau: i16,
    /// Position gain in 1/32 N·m/rad.
    pub kp: i16,
    /// Velocity gain in 1/16 N·m·s/rad.
    pub kd: i16,
    /// `reserve[3]`, passed through.
    pub reserve: [u32; 3],
}

impl WireMotorCmd {
    /// Size on the wire.
    pub const LEN: usize = 27;

    /// What the SDK's `InitCmdData` writes into every slot: servo mode, both loops disabled by
    /// their sentinels, no torque and no gains. The motor applies no torque.
    pub const PASSIVE: Self = Self { mode: MODE_SERVO, q: POS_STOP_F, dq: VEL_STOP_F, tau: 0, kp: 0, kd: 0, reserve: [0; 3] };

    fn put(&self, p: &mut Put<'_>) {
        p.u8(self.mode);
        p.f32(self.q);
        p.f32(self.dq);
        p.i16(self.tau);
        p.i16(self.kp);
        p.i16(self.kd);
        for r in self.reserve {
            p.u32(r);
        }
    }

    fn take(t: &mut Take<'_>) -> Self {
        Self { mode: t.u8(), q: t.f32(), dq: t.f32(), tau: t.i16(), kp: t.i16(), kd: t.i16(), reserve: [t.u32(), t.u32(), t.u32()] }
    }
}

/// The low-level command datagram, wire values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowCmdDatagram {
    /// Bytes 0..10.
    pub header: PacketHeader,
    /// All 20 motor slots in SDK order; only 0..12 drive joints.
    pub motors: [WireMotorCmd; NUM_MOTOR_SLOTS],
    /// Foot LEDs, (r, g, b) per leg.
    pub led: [[u8; 3]; 4],
    /// Raw `wirelessRemote` bytes (ignored by the robot on a command; echoed as given).
    pub wireless_remote: [u8; 40],
    /// `reserve`; its upper two bytes (604–605) are not covered by the CRC.
    pub reserve: u32,
}

impl Default for LowCmdDatagram {
    fn default() -> Self {
        Self::passive()
    }
}

impl LowCmdDatagram {
    /// Datagram length, bytes.
    pub const LEN: usize = 610;
    /// Offset of motor slot 0.
    pub const MOTORS_OFFSET: usize = 10;
    /// Offset of `led`.
    pub const LED_OFFSET: usize = 550;
    /// Offset of `wirelessRemote`.
    pub const REMOTE_OFFSET: usize = 562;
    /// Offset of `reserve`.
    pub const RESERVE_OFFSET: usize = 602;
    /// Offset of the CRC.
    pub const CRC_OFFSET: usize = 606;

    /// The packet `InitCmdData(LowCmd&)` builds for low level: every slot [`WireMotorCmd::PASSIVE`].
    pub const fn passive() -> Self {
        Self {
            header: PacketHeader::LOW_LEVEL,
            motors: [WireMotorCmd::PASSIVE; NUM_MOTOR_SLOTS],
            led: [[0; 3]; 4],
            wireless_remote: [0; 40],
            reserve: 0,
        }
    }

    /// Write the datagram, CRC included, into `out`. Allocates nothing.
    pub fn encode(&self, out: &mut [u8; Self::LEN]) {
        let mut p = Put::new(out);
        self.header.put(&mut p);
        for m in &self.motors {
            m.put(&mut p);
        }
        for led in &self.led {
            p.bytes(led);
        }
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
        let motors = core::array::from_fn(|_| WireMotorCmd::take(&mut t));
        let led = core::array::from_fn(|_| t.array::<3>());
        let wireless_remote = t.array::<40>();
        let reserve = t.u32();
        debug_assert_eq!(t.at, Self::CRC_OFFSET);
        Self { header, motors, led, wireless_remote, reserve }
    }
}
