//! The A1 packet CRC (a1.md A.6).
//!
//! Unitree's `crc32(uint32_t* p, uint32_t len)` runs over 32-bit words read as little-endian
//! `uint32_t`, each word MSB first, register initialised to 0xFFFFFFFF, polynomial 0x04C11DB7, no
//! reflection, no final XOR. That is CRC-32/MPEG-2 over the byte stream in which every 4-byte word
//! has its bytes reversed, so a byte-wise MPEG-2 table fed `b3, b2, b1, b0` of each word computes it.
//!
//! Coverage: the first `(packet_len / 4) − 1` words; the CRC is stored little-endian in the last
//! four bytes. For the 610-byte LowCmd that is bytes 0..604 (604–605 are *not* covered); for the
//! 771-byte LowState bytes 0..764 (764–766 are not covered).
//!
//! ```
//! // CRC-32/MPEG-2 check value.
//! assert_eq!(hal::crc::mpeg2(b"123456789"), 0x0376_E6E7);
//! ```

/// CRC-32/MPEG-2 polynomial (normal form).
pub const POLY: u32 = 0x04C1_1DB7;
/// Initial register value.
pub const INIT: u32 = 0xFFFF_FFFF;

/// Byte-wise MPEG-2 table, built at compile time.
const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = (i as u32) << 24;
        let mut bit = 0;
        while bit < 8 {
            c = if c & 0x8000_0000 != 0 { (c << 1) ^ POLY } else { c << 1 };
            bit += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
};

#[inline]
fn update_byte(crc: u32, byte: u8) -> u32 {
    (crc << 8) ^ TABLE[((crc >> 24) as u8 ^ byte) as usize]
}

/// CRC-32/MPEG-2 of a byte stream (poly 0x04C11DB7, init 0xFFFFFFFF, no reflection, no final XOR).
pub fn mpeg2(bytes: &[u8]) -> u32 {
    bytes.iter().fold(INIT, |crc, &b| update_byte(crc, b))
}

/// Unitree's word CRC over `words.len() / 4` little-endian words of `words` (a trailing partial
/// word is ignored, as the SDK's `len` is a word count).
pub fn unitree_words(words: &[u8]) -> u32 {
    let mut crc = INIT;
    for w in words.chunks_exact(4) {
        // The SDK processes the LE word MSB first: its bytes in the order b3, b2, b1, b0.
        crc = update_byte(crc, w[3]);
        crc = update_byte(crc, w[2]);
        crc = update_byte(crc, w[1]);
        crc = update_byte(crc, w[0]);
    }
    crc
}

/// Number of bytes the CRC of a packet of `packet_len` bytes covers: `((len >> 2) − 1) · 4`.
pub const fn covered_len(packet_len: usize) -> usize {
    ((packet_len >> 2) - 1) * 4
}

/// The CRC a packet of `packet.len()` bytes must carry (computed over its covered prefix).
///
/// Returns `None` for packets shorter than 8 bytes (no word to cover plus a CRC slot).
pub fn packet_crc(packet: &[u8]) -> Option<u32> {
    if packet.len() < 8 {
        return None;
    }
    Some(unitree_words(&packet[..covered_len(packet.len())]))
}

/// The CRC stored in the last four bytes of `packet` (little-endian).
pub fn stored_crc(packet: &[u8]) -> Option<u32> {
    let n = packet.len();
    if n < 4 {
        return None;
    }
    Some(u32::from_le_bytes([packet[n - 4], packet[n - 3], packet[n - 2], packet[n - 1]]))
}

/// Compute the packet CRC and store it in the last four bytes.
///
/// # Panics
/// Never for packets of at least 8 bytes; shorter ones are left unchanged.
pub fn seal(packet: &mut [u8]) {
    if let Some(crc) = packet_crc(packet) {
        let n = packet.len();
        packet[n - 4..].copy_from_slice(&crc.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SDK routine as a1.md A.6 describes it, bit by bit (also ACT `crc32_core`).
    fn sdk_bitwise(words: &[u32]) -> u32 {
        let mut crc = INIT;
        for &data in words {
            let mut xbit = 1u32 << 31;
            for _ in 0..32 {
                if crc & 0x8000_0000 != 0 {
                    crc = (crc << 1) ^ POLY;
                } else {
                    crc <<= 1;
                }
                if data & xbit != 0 {
                    crc ^= POLY;
                }
                xbit >>= 1;
            }
        }
        crc
    }

    #[test]
    fn mpeg2_check_value() {
        assert_eq!(mpeg2(b"123456789"), 0x0376_E6E7);
        // The independent crates.io implementation agrees.
        let oracle = ::crc::Crc::<u32>::new(&::crc::CRC_32_MPEG_2);
        assert_eq!(oracle.checksum(b"123456789"), 0x0376_E6E7);
    }

    #[test]
    fn word_crc_equals_the_sdk_bit_loop_and_mpeg2_of_reversed_words() {
        let oracle = ::crc::Crc::<u32>::new(&::crc::CRC_32_MPEG_2);
        let mut x = 0x1234_5678u32;
        for len_words in [1usize, 2, 7, 151, 191] {
            let mut bytes = Vec::new();
            for _ in 0..len_words {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                bytes.extend_from_slice(&x.to_le_bytes());
            }
            let words: Vec<u32> = bytes.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            let reversed: Vec<u8> = bytes.chunks_exact(4).flat_map(|c| [c[3], c[2], c[1], c[0]]).collect();
            let ours = unitree_words(&bytes);
            assert_eq!(ours, sdk_bitwise(&words), "{len_words} words");
            assert_eq!(ours, oracle.checksum(&reversed), "{len_words} words");
        }
    }

    #[test]
    fn word_crc_known_answer_from_independent_implementation() {
        // Words whose MSB-first bytes spell "12345678": the SDK CRC is MPEG-2("12345678") =
        // 0x49E3C2FB (computed with a separate Python bit loop, and by the crates.io oracle).
        let le = [b'4', b'3', b'2', b'1', b'8', b'7', b'6', b'5'];
        let oracle = ::crc::Crc::<u32>::new(&::crc::CRC_32_MPEG_2);
        assert_eq!(unitree_words(&le), 0x49E3_C2FB);
        assert_eq!(unitree_words(&le), oracle.checksum(b"12345678"));
        assert_eq!(unitree_words(&le), sdk_bitwise(&[0x3132_3334, 0x3536_3738]));
    }

    #[test]
    fn coverage_matches_the_sdk_word_counts() {
        assert_eq!(covered_len(610) / 4, 151);
        assert_eq!(covered_len(771) / 4, 191);
        assert_eq!(covered_len(113) / 4, 27);
        assert_eq!(covered_len(610), 604);
        assert_eq!(covered_len(771), 764);
    }

    #[test]
    fn short_packets_have_no_crc_and_seal_leaves_them() {
        assert_eq!(packet_crc(&[0; 7]), None);
        assert_eq!(stored_crc(&[1, 2, 3]), None);
        let mut p = [9u8; 5];
        seal(&mut p);
        assert_eq!(p, [9; 5]);
    }
}
