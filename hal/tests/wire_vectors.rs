//! Byte-exact vectors written by hand from the wire tables of a1.md A.5 (offsets and encodings),
//! not produced by our encoder. Their CRCs were computed by a separate Python bit loop
//! (CRC-32/MPEG-2 over byte-reversed words) and are re-checked here with the crates.io `crc` crate.

use hal::wire::remote::{keys, WirelessRemote};
use hal::wire::{DecodeError, LowCmdDatagram, LowStateDatagram, PacketHeader, WireMotorCmd};

fn oracle_crc(packet: &[u8]) -> u32 {
    let words = (packet.len() >> 2) - 1;
    let reversed: Vec<u8> = packet[..4 * words].chunks_exact(4).flat_map(|w| [w[3], w[2], w[1], w[0]]).collect();
    crc::Crc::<u32>::new(&crc::CRC_32_MPEG_2).checksum(&reversed)
}

/// LowCmd: header, every slot passive (mode 0x0A, PosStopF, VelStopF), motor 0 and motor 11 set.
fn hand_written_cmd() -> [u8; 610] {
    let mut b = [0u8; 610];
    b[0] = 0xFF; // levelFlag
    b[1..3].copy_from_slice(&[0x34, 0x12]); // commVersion 0x1234
    b[3..5].copy_from_slice(&[0x02, 0x00]); // robotID 2
    b[5..9].copy_from_slice(&[0x78, 0x56, 0x34, 0x12]); // SN
    b[9] = 0x07; // bandWidth
    for i in 0..20 {
        let o = 10 + 27 * i;
        b[o] = 0x0A;
        b[o + 1..o + 5].copy_from_slice(&[0xB9, 0xD2, 0xFF, 0x4E]); // PosStopF
        b[o + 5..o + 9].copy_from_slice(&[0x00, 0x00, 0x7A, 0x46]); // VelStopF
    }
    // Motor 0 (FR hip): q 0.5, dq −1.0, tau 1.5 N·m = 384/256, Kp 20 = 640/32, Kd 0.75 = 12/16.
    let o = 10;
    b[o + 1..o + 5].copy_from_slice(&[0x00, 0x00, 0x00, 0x3F]);
    b[o + 5..o + 9].copy_from_slice(&[0x00, 0x00, 0x80, 0xBF]);
    b[o + 9..o + 11].copy_from_slice(&[0x80, 0x01]);
    b[o + 11..o + 13].copy_from_slice(&[0x80, 0x02]);
    b[o + 13..o + 15].copy_from_slice(&[0x0C, 0x00]);
    // Motor 11 (RL calf): q −1.8 (0xBFE66666), dq 0, tau −2 N·m = −512, Kp 0, Kd 3 = 48/16.
    let o = 10 + 27 * 11;
    b[o + 1..o + 5].copy_from_slice(&[0x66, 0x66, 0xE6, 0xBF]);
    b[o + 5..o + 9].copy_from_slice(&[0, 0, 0, 0]);
    b[o + 9..o + 11].copy_from_slice(&[0x00, 0xFE]);
    b[o + 11..o + 13].copy_from_slice(&[0x00, 0x00]);
    b[o + 13..o + 15].copy_from_slice(&[0x30, 0x00]);
    b[550..553].copy_from_slice(&[255, 0, 0]); // FR LED red
    b[602..606].copy_from_slice(&[0x01, 0x02, 0x03, 0x04]); // reserve
    b[606..610].copy_from_slice(&0x5785_57E7u32.to_le_bytes()); // CRC (Python oracle)
    b
}

/// LowState: IMU, motor 4 (FL thigh), foot forces, tick just below the wrap, L2+B pressed.
fn hand_written_state() -> [u8; 771] {
    let mut s = [0u8; 771];
    s[0] = 0xFF;
    s[10..14].copy_from_slice(&[0, 0, 0x80, 0x3F]); // quaternion w = 1
    s[26..30].copy_from_slice(&[0, 0, 0, 0x3F]); // gyroscope x = 0.5
    s[46..50].copy_from_slice(&[0xC3, 0xF5, 0x1C, 0x41]); // accelerometer z = 9.81
    s[62] = 0xE8; // IMU temperature −24
    let o = 63 + 32 * 4;
    s[o] = 0x0A;
    s[o + 1..o + 5].copy_from_slice(&[0x66, 0x66, 0x66, 0x3F]); // q 0.9
    s[o + 5..o + 9].copy_from_slice(&[0, 0, 0x20, 0xC0]); // dq −2.5
    s[o + 9..o + 11].copy_from_slice(&[0xF6, 0xFF]); // ddq −10 (unscaled)
    s[o + 11..o + 13].copy_from_slice(&[0x80, 0xFC]); // tauEst −896/256 = −3.5
    s[o + 23] = 0x2A; // temperature 42
    s[703..705].copy_from_slice(&[0x64, 0x00]); // footForce FR 100
    s[705..707].copy_from_slice(&[0xFB, 0xFF]); // footForce FL −5
    s[711..713].copy_from_slice(&[0xAA, 0xAA]); // footForceEst slot
    s[719..723].copy_from_slice(&[0xF0, 0xFF, 0xFF, 0xFF]); // tick 0xFFFFFFF0
    s[725] = 0x20; // remote keys, low byte: L2
    s[726] = 0x02; // remote keys, high byte: B
    s[763..767].copy_from_slice(&[9, 8, 7, 6]); // reserve
    s[767..771].copy_from_slice(&0x2F43_9E4Au32.to_le_bytes()); // CRC (Python oracle)
    s
}

#[test]
fn hand_written_crcs_agree_with_the_crates_io_oracle() {
    let c = hand_written_cmd();
    assert_eq!(oracle_crc(&c), 0x5785_57E7);
    assert_eq!(hal::crc::packet_crc(&c), Some(0x5785_57E7));
    let s = hand_written_state();
    assert_eq!(oracle_crc(&s), 0x2F43_9E4A);
    assert_eq!(hal::crc::packet_crc(&s), Some(0x2F43_9E4A));
}

#[test]
fn encoder_reproduces_the_hand_written_command() {
    let mut d = LowCmdDatagram::passive();
    d.header = PacketHeader { level_flag: 0xFF, comm_version: 0x1234, robot_id: 2, sn: 0x1234_5678, bandwidth: 7 };
    d.motors[0] = WireMotorCmd { mode: 0x0A, q: 0.5, dq: -1.0, tau: 384, kp: 640, kd: 12, reserve: [0; 3] };
    d.motors[11] = WireMotorCmd { mode: 0x0A, q: -1.8, dq: 0.0, tau: -512, kp: 0, kd: 48, reserve: [0; 3] };
    d.led[0] = [255, 0, 0];
    d.reserve = 0x0403_0201;
    let bytes = d.to_bytes();
    let expected = hand_written_cmd();
    for (i, (a, b)) in bytes.iter().zip(expected.iter()).enumerate() {
        assert_eq!(a, b, "byte {i}");
    }
    assert_eq!(LowCmdDatagram::decode(&expected), Ok(d));
}

#[test]
fn the_mapping_produces_the_hand_written_motor_counts() {
    let mut cmd = msgs::LowCmd::default();
    for m in &mut cmd.motors {
        *m = msgs::MotorCmd { q: robot::wire::POS_STOP_F as f64, dq: robot::wire::VEL_STOP_F as f64, motor_mode: 0x0A, ..Default::default() };
    }
    cmd.motors[0] = msgs::MotorCmd { q: 0.5, dq: -1.0, tau: 1.5, kp: 20.0, kd: 0.75, motor_mode: 0x0A, _pad: [0; 7] };
    // −2.001 N·m truncates toward zero to −512 counts, as the SDK's cvttss2si does.
    cmd.motors[11] = msgs::MotorCmd { q: -1.8, dq: 0.0, tau: -2.001, kp: 0.0, kd: 3.0, motor_mode: 0x0A, _pad: [0; 7] };
    let mut d = LowCmdDatagram::passive();
    let sat = hal::mapping::low_cmd_to_datagram(&cmd, &mut d);
    assert!(!sat.any());
    let expected = hand_written_cmd();
    let bytes = d.to_bytes();
    for slot in [0usize, 1, 11, 12, 19] {
        let o = 10 + 27 * slot;
        assert_eq!(bytes[o..o + 27], expected[o..o + 27], "motor slot {slot}");
    }
}

#[test]
fn decoder_reads_the_hand_written_state() {
    let d = LowStateDatagram::decode(&hand_written_state()).unwrap();
    assert_eq!(d.header.level_flag, 0xFF);
    assert_eq!(d.imu.quaternion_wxyz, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(d.imu.gyroscope, [0.5, 0.0, 0.0]);
    assert_eq!(d.imu.accelerometer, [0.0, 0.0, 9.81]);
    assert_eq!(d.imu.temperature, -24);
    let m = d.motors[4];
    assert_eq!((m.mode, m.q, m.dq, m.ddq, m.tau_est, m.temperature), (0x0A, 0.9, -2.5, -10, -896, 42));
    assert_eq!(d.foot_force, [100, -5, 0, 0]);
    assert_eq!(d.foot_force_est[0], 0xAAAAu16 as i16);
    assert_eq!(d.tick, 0xFFFF_FFF0);
    assert!(WirelessRemote::parse(&d.wireless_remote).pressed(keys::L2 | keys::B));
    assert_eq!(d.reserve, 0x0607_0809);
    // Re-encoding gives the same 771 bytes.
    assert_eq!(d.to_bytes(), hand_written_state());

    // And the topic: SDK (w,x,y,z) → (x,y,z,w), tauEst / 256, FL thigh at index 4.
    let mut s = msgs::LowState::default();
    hal::mapping::datagram_to_low_state(&d, 5, &Default::default(), &mut s);
    assert_eq!(s.imu.quaternion_xyzw, [0.0, 0.0, 0.0, 1.0]);
    assert_eq!(s.motors[4].tau_est, -3.5);
    assert_eq!(s.motors[4].q, 0.9f32 as f64);
    assert_eq!(s.foot_force[1], -5.0);
}

#[test]
fn command_bytes_604_and_605_are_not_covered_by_the_crc() {
    let good = hand_written_cmd();
    let mut b = good;
    b[604] ^= 0xFF;
    b[605] ^= 0x5A;
    let d = LowCmdDatagram::decode(&b).expect("604-605 are outside the 151 covered words");
    assert_eq!(d.reserve, u32::from_le_bytes([0x01, 0x02, 0x03 ^ 0xFF, 0x04 ^ 0x5A]));
    // The byte just before is covered.
    let mut b = good;
    b[603] ^= 1;
    assert!(matches!(LowCmdDatagram::decode(&b), Err(DecodeError::Crc { stored: 0x5785_57E7, .. })));
    // So is the first byte.
    let mut b = good;
    b[0] ^= 1;
    assert!(LowCmdDatagram::decode(&b).is_err());
}

#[test]
fn state_bytes_764_to_766_are_not_covered_by_the_crc() {
    let good = hand_written_state();
    let mut b = good;
    b[764] ^= 0x11;
    b[765] ^= 0x22;
    b[766] ^= 0x33;
    assert!(LowStateDatagram::decode(&b).is_ok());
    let mut b = good;
    b[763] ^= 1;
    assert!(matches!(LowStateDatagram::decode(&b), Err(DecodeError::Crc { .. })));
}

#[test]
fn lengths_are_checked_exactly() {
    let s = hand_written_state();
    assert_eq!(LowStateDatagram::decode(&s[..770]), Err(DecodeError::Length { expected: 771, found: 770 }));
    let mut long = s.to_vec();
    long.push(0);
    assert_eq!(LowStateDatagram::decode(&long), Err(DecodeError::Length { expected: 771, found: 772 }));
    // The public C structs' sizes (891 / 730 B) are not the wire's.
    assert!(LowStateDatagram::decode(&[0u8; 891]).is_err());
    assert!(LowCmdDatagram::decode(&[0u8; 730]).is_err());
    assert_eq!(LowCmdDatagram::decode(&hand_written_cmd()[..609]), Err(DecodeError::Length { expected: 610, found: 609 }));
}

#[test]
fn field_offsets_match_the_table() {
    assert_eq!(LowCmdDatagram::MOTORS_OFFSET + 20 * WireMotorCmd::LEN, LowCmdDatagram::LED_OFFSET);
    assert_eq!(LowCmdDatagram::LED_OFFSET + 12, LowCmdDatagram::REMOTE_OFFSET);
    assert_eq!(LowCmdDatagram::REMOTE_OFFSET + 40 + 4, LowCmdDatagram::CRC_OFFSET);
    assert_eq!(LowCmdDatagram::CRC_OFFSET + 4, LowCmdDatagram::LEN);
    assert_eq!(LowStateDatagram::MOTORS_OFFSET + 20 * hal::wire::WireMotorState::LEN, LowStateDatagram::FOOT_FORCE_OFFSET);
    assert_eq!(LowStateDatagram::FOOT_FORCE_OFFSET + 16, LowStateDatagram::TICK_OFFSET);
    assert_eq!(LowStateDatagram::CRC_OFFSET + 4, LowStateDatagram::LEN);
}
