//! Property tests: the decoders never panic on any input, and encoding is byte-exact both ways.

use hal::mapping::{encode_scaled, Clip};
use hal::wire::{LowCmdDatagram, LowStateDatagram};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn decoders_never_panic_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let _ = LowStateDatagram::decode(&bytes);
        let _ = LowStateDatagram::decode_ignoring_crc(&bytes);
        let _ = LowCmdDatagram::decode(&bytes);
        let _ = LowCmdDatagram::decode_ignoring_crc(&bytes);
        let _ = hal::tools::decode_state(&bytes, true);
        let _ = hal::tools::decode_cmd(&bytes, true);
        let _ = hal::crc::packet_crc(&bytes);
        let _ = hal::crc::stored_crc(&bytes);
    }

    #[test]
    fn decoders_never_panic_near_the_exact_lengths(len in 600usize..780, seed in any::<u64>()) {
        let mut x = seed | 1;
        let bytes: Vec<u8> = (0..len).map(|_| { x ^= x << 13; x ^= x >> 7; x ^= x << 17; x as u8 }).collect();
        let r = LowStateDatagram::decode_ignoring_crc(&bytes);
        prop_assert_eq!(r.is_ok(), len == 771);
        let r = LowCmdDatagram::decode_ignoring_crc(&bytes);
        prop_assert_eq!(r.is_ok(), len == 610);
    }

    #[test]
    fn any_sealed_state_round_trips_byte_exactly(body in proptest::collection::vec(any::<u8>(), 771)) {
        let mut bytes = [0u8; 771];
        bytes.copy_from_slice(&body);
        hal::crc::seal(&mut bytes);
        let d = LowStateDatagram::decode(&bytes).expect("sealed");
        prop_assert_eq!(d.to_bytes(), bytes);
        // Without the seal, a random CRC is almost surely wrong and then refused.
        let mut unsealed = bytes;
        unsealed[767] ^= 0x80;
        prop_assert!(LowStateDatagram::decode(&unsealed).is_err());
    }

    #[test]
    fn any_sealed_command_round_trips_byte_exactly(body in proptest::collection::vec(any::<u8>(), 610)) {
        let mut bytes = [0u8; 610];
        bytes.copy_from_slice(&body);
        hal::crc::seal(&mut bytes);
        let d = LowCmdDatagram::decode(&bytes).expect("sealed");
        prop_assert_eq!(d.to_bytes(), bytes);
    }

    #[test]
    fn scaled_encoding_never_wraps(value in -1e7f64..1e7, scale in prop_oneof![Just(256.0), Just(32.0), Just(16.0)]) {
        let (counts, clip) = encode_scaled(value, scale, false);
        // Same sign (or zero), never larger in magnitude than the value.
        prop_assert!((counts as f64) * value >= 0.0);
        prop_assert!((counts as f64 / scale).abs() <= value.abs() + 1e-12);
        match clip {
            Clip::None => prop_assert_eq!(counts as f64, (value * scale).trunc()),
            Clip::Range => prop_assert!((value * scale).abs() >= 32767.0 && counts.unsigned_abs() == 32767),
            _ => prop_assert!(false, "unexpected clip {:?}", clip),
        }
    }

    #[test]
    fn mapped_commands_round_trip_within_one_count(tau in -127.0f64..127.0, kp in 0.0f64..1023.0, kd in 0.0f64..2047.0, q in -10.0f64..10.0) {
        let mut cmd = msgs::LowCmd::default();
        for m in &mut cmd.motors {
            *m = msgs::MotorCmd { q, dq: -q, tau, kp, kd, motor_mode: 0x0A, _pad: [0; 7] };
        }
        let mut d = LowCmdDatagram::passive();
        let sat = hal::mapping::low_cmd_to_datagram(&cmd, &mut d);
        prop_assert!(!sat.any());
        let back = hal::mapping::datagram_to_low_cmd(&LowCmdDatagram::decode(&d.to_bytes()).unwrap());
        for m in &back.motors {
            prop_assert!((m.tau - tau).abs() < 1.0 / 256.0);
            prop_assert!((m.kp - kp).abs() < 1.0 / 32.0 && m.kp <= kp);
            prop_assert!((m.kd - kd).abs() < 1.0 / 16.0 && m.kd <= kd);
            prop_assert_eq!(m.q, q as f32 as f64);
        }
    }
}
