//! AFL target: every decoder of the hal on arbitrary bytes. A crash is a bug: the decoders must
//! return an error, never panic, and a datagram they accept must re-encode to the same bytes.

use hal::mapping::{datagram_to_low_state, FootForceCalibration, TickUnwrapper};
use hal::wire::{LowCmdDatagram, LowStateDatagram};

fn main() {
    afl::fuzz!(|data: &[u8]| {
        if let Ok(d) = LowStateDatagram::decode_ignoring_crc(data) {
            let bytes = d.to_bytes();
            assert_eq!(bytes[..LowStateDatagram::CRC_OFFSET], data[..LowStateDatagram::CRC_OFFSET]);
            let mut s = msgs::LowState::default();
            let mut ticks = TickUnwrapper::new();
            let (t, _) = ticks.update(d.tick);
            datagram_to_low_state(&d, t.saturating_mul(1000), &FootForceCalibration::default(), &mut s);
        }
        let _ = LowStateDatagram::decode(data);
        if let Ok(d) = LowCmdDatagram::decode_ignoring_crc(data) {
            assert_eq!(d.to_bytes()[..LowCmdDatagram::CRC_OFFSET], data[..LowCmdDatagram::CRC_OFFSET]);
            let _ = hal::mapping::datagram_to_low_cmd(&d);
        }
        let _ = LowCmdDatagram::decode(data);
        let _ = hal::tools::decode_state(data, true);
        let _ = hal::tools::decode_cmd(data, true);
        if let Ok(text) = std::str::from_utf8(data) {
            let _ = hal::tools::encode_cmd(text);
        }
    });
}
