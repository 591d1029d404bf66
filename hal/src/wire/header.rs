//! The 10-byte head shared by both datagrams (offsets 0..10).

use super::bytes::{Put, Take};

/// `levelFlag`, `commVersion`, `robotID`, `SN`, `bandWidth` (a1.md A.5). The SDK echoes what the
/// user sets for a command and ignores these on receive; their meaning on A1 is not documented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PacketHeader {
    /// 0xff for low level ([`robot::wire::LOWLEVEL`]).
    pub level_flag: u8,
    /// `commVersion`.
    pub comm_version: u16,
    /// `robotID`.
    pub robot_id: u16,
    /// `SN`.
    pub sn: u32,
    /// `bandWidth`.
    pub bandwidth: u8,
}

impl PacketHeader {
    /// Size on the wire.
    pub const LEN: usize = 10;

    /// The header the SDK's `InitCmdData` writes: low level, everything else zero.
    pub const LOW_LEVEL: Self = Self { level_flag: robot::wire::LOWLEVEL, comm_version: 0, robot_id: 0, sn: 0, bandwidth: 0 };

    pub(crate) fn put(&self, p: &mut Put<'_>) {
        p.u8(self.level_flag);
        p.u16(self.comm_version);
        p.u16(self.robot_id);
        p.u32(self.sn);
        p.u8(self.bandwidth);
    }

    pub(crate) fn take(t: &mut Take<'_>) -> Self {
        Self { level_flag: t.u8(), comm_version: t.u16(), robot_id: t.u16(), sn: t.u32(), bandwidth: t.u8() }
    }
}
