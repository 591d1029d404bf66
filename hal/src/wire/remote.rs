//! The 40-byte `wirelessRemote` block of a LowState (SDK `unitree_joystick.h`,
//! `xRockerBtnDataStruct`): `head[2]`, a 16-bit key bitfield, five f32 axes, 16 idle bytes.

/// Key bits of the bitfield (bit 0 .. 15), SDK order.
pub mod keys {
    /// R1.
    pub const R1: u16 = 1 << 0;
    /// L1.
    pub const L1: u16 = 1 << 1;
    /// start.
    pub const START: u16 = 1 << 2;
    /// select.
    pub const SELECT: u16 = 1 << 3;
    /// R2.
    pub const R2: u16 = 1 << 4;
    /// L2.
    pub const L2: u16 = 1 << 5;
    /// F1.
    pub const F1: u16 = 1 << 6;
    /// F2.
    pub const F2: u16 = 1 << 7;
    /// A.
    pub const A: u16 = 1 << 8;
    /// B.
    pub const B: u16 = 1 << 9;
    /// X.
    pub const X: u16 = 1 << 10;
    /// Y.
    pub const Y: u16 = 1 << 11;
    /// Up.
    pub const UP: u16 = 1 << 12;
    /// Right.
    pub const RIGHT: u16 = 1 << 13;
    /// Down.
    pub const DOWN: u16 = 1 << 14;
    /// Left.
    pub const LEFT: u16 = 1 << 15;

    /// Names in bit order, for configuration files.
    pub const NAMES: [&str; 16] = ["R1", "L1", "start", "select", "R2", "L2", "F1", "F2", "A", "B", "X", "Y", "up", "right", "down", "left"];

    /// The bit of a key name (case-insensitive), if known.
    pub fn from_name(name: &str) -> Option<u16> {
        NAMES.iter().position(|n| n.eq_ignore_ascii_case(name)).map(|i| 1 << i)
    }

    /// The mask of a list of key names, or the first unknown name.
    pub fn mask_of<S: AsRef<str>>(names: &[S]) -> Result<u16, String> {
        names.iter().try_fold(0u16, |m, n| from_name(n.as_ref()).map(|b| m | b).ok_or_else(|| n.as_ref().to_string()))
    }
}

/// The parsed remote block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WirelessRemote {
    /// Pressed keys, bit i = [`keys::NAMES`]\[i\].
    pub keys: u16,
    /// Left stick x.
    pub lx: f32,
    /// Right stick x.
    pub rx: f32,
    /// Right stick y.
    pub ry: f32,
    /// L2 analogue value.
    pub l2: f32,
    /// Left stick y.
    pub ly: f32,
}

impl WirelessRemote {
    /// Parse the raw block.
    pub fn parse(raw: &[u8; 40]) -> Self {
        let f = |at: usize| f32::from_le_bytes([raw[at], raw[at + 1], raw[at + 2], raw[at + 3]]);
        Self { keys: u16::from_le_bytes([raw[2], raw[3]]), lx: f(4), rx: f(8), ry: f(12), l2: f(16), ly: f(20) }
    }

    /// Write into a raw block (head and idle bytes untouched).
    pub fn write(&self, raw: &mut [u8; 40]) {
        raw[2..4].copy_from_slice(&self.keys.to_le_bytes());
        for (k, v) in [self.lx, self.rx, self.ry, self.l2, self.ly].into_iter().enumerate() {
            raw[4 + 4 * k..8 + 4 * k].copy_from_slice(&v.to_le_bytes());
        }
    }

    /// Whether every key of `mask` is pressed (an empty mask is never "pressed").
    pub fn pressed(&self, mask: u16) -> bool {
        mask != 0 && self.keys & mask == mask
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_bits_sit_at_bytes_2_and_3_little_endian() {
        let mut raw = [0u8; 40];
        raw[2] = 0x20; // bit 5: L2
        raw[3] = 0x02; // bit 9: B
        let r = WirelessRemote::parse(&raw);
        assert_eq!(r.keys, keys::L2 | keys::B);
        assert!(r.pressed(keys::L2 | keys::B));
        assert!(!r.pressed(keys::L2 | keys::A));
        assert!(!r.pressed(0));
        raw[4..8].copy_from_slice(&0.5f32.to_le_bytes());
        assert_eq!(WirelessRemote::parse(&raw).lx, 0.5);
        let mut back = [0u8; 40];
        WirelessRemote::parse(&raw).write(&mut back);
        assert_eq!(back, raw);
    }

    #[test]
    fn names_map_to_bits() {
        assert_eq!(keys::mask_of(&["L2", "b"]), Ok(keys::L2 | keys::B));
        assert_eq!(keys::mask_of(&["L2", "Q"]), Err("Q".to_string()));
        assert_eq!(keys::from_name("left"), Some(keys::LEFT));
    }
}
