//! The two low-level datagrams as they travel on the wire (a1.md A.5), *not* the SDK's public
//! structs: a [`LowCmdDatagram`] is 610 bytes, a [`LowStateDatagram`] 771 bytes, little-endian and
//! packed, with compact i16 encodings of torque and gains, and the word CRC of [`crate::crc`] in
//! the last four bytes.
//!
//! The types hold wire values (f32, raw i16 counts, raw reserve words) so that
//! `decode(encode(d)) == d` and `encode(decode(bytes)) == bytes` hold exactly; scaling to SI units
//! and the saturation checks live in [`crate::mapping`].

mod bytes;
mod header;
mod low_cmd;
mod low_state;
pub mod remote;

pub use header::PacketHeader;
pub use low_cmd::{LowCmdDatagram, WireMotorCmd};
pub use low_state::{LowStateDatagram, WireImu, WireMotorState};

/// Why a received buffer is not a datagram of the expected kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The buffer does not have the datagram's exact length.
    #[error("wrong length: {found} bytes, expected {expected}")]
    Length {
        /// Bytes required.
        expected: usize,
        /// Bytes given.
        found: usize,
    },
    /// The stored CRC does not match the one computed over the covered words.
    #[error("CRC mismatch: stored 0x{stored:08X}, computed 0x{computed:08X}")]
    Crc {
        /// CRC in the last four bytes.
        stored: u32,
        /// CRC of the covered prefix.
        computed: u32,
    },
}

/// Check `bytes` for the exact length `N` and, if `check_crc`, for a matching CRC.
pub(crate) fn check<const N: usize>(bytes: &[u8], check_crc: bool) -> Result<&[u8; N], DecodeError> {
    let arr: &[u8; N] = bytes.try_into().map_err(|_| DecodeError::Length { expected: N, found: bytes.len() })?;
    if check_crc {
        let computed = crate::crc::unitree_words(&arr[..crate::crc::covered_len(N)]);
        let stored = u32::from_le_bytes([arr[N - 4], arr[N - 3], arr[N - 2], arr[N - 1]]);
        if stored != computed {
            return Err(DecodeError::Crc { stored, computed });
        }
    }
    Ok(arr)
}
