//! Encode and decode cost of the two datagrams, with and without the topic mapping.
//!
//! `cargo bench -p hal --bench codec`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hal::mapping::{datagram_to_low_state, low_cmd_to_datagram, low_state_to_datagram, FootForceCalibration};
use hal::wire::{LowCmdDatagram, LowStateDatagram};
use msgs::{LowCmd, LowState, MotorCmd};

fn command() -> LowCmd {
    let mut c = LowCmd::default();
    for (i, m) in c.motors.iter_mut().enumerate() {
        *m = MotorCmd { q: robot::STAND_POSE[i], dq: 0.1, tau: 1.25, kp: 40.0, kd: 2.0, motor_mode: 0x0A, _pad: [0; 7] };
    }
    c
}

fn state_bytes() -> [u8; LowStateDatagram::LEN] {
    let mut s = LowState::default();
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
    s.imu.accelerometer = [0.0, 0.0, 9.81];
    for (i, m) in s.motors.iter_mut().enumerate() {
        m.q = robot::STAND_POSE[i];
        m.tau_est = 2.5;
    }
    let mut d = LowStateDatagram::default();
    low_state_to_datagram(&s, 123_456, &FootForceCalibration::default(), &mut d);
    d.to_bytes()
}

fn bench(c: &mut Criterion) {
    let cmd = command();
    let mut out = [0u8; LowCmdDatagram::LEN];
    let mut d = LowCmdDatagram::passive();
    c.bench_function("crc/lowcmd_151_words", |b| b.iter(|| hal::crc::unitree_words(black_box(&out[..604]))));
    c.bench_function("encode/lowcmd_map_encode_crc", |b| {
        b.iter(|| {
            let sat = low_cmd_to_datagram(black_box(&cmd), &mut d);
            d.encode(&mut out);
            black_box((&out, sat));
        })
    });
    let bytes = state_bytes();
    let cal = FootForceCalibration::default();
    let mut s = LowState::default();
    c.bench_function("decode/lowstate_crc_decode", |b| b.iter(|| black_box(LowStateDatagram::decode(black_box(&bytes)).ok())));
    c.bench_function("decode/lowstate_crc_decode_map", |b| {
        b.iter(|| {
            if let Ok(d) = LowStateDatagram::decode(black_box(&bytes)) {
                datagram_to_low_state(&d, 1000, &cal, &mut s);
            }
            black_box(&s);
        })
    });
    c.bench_function("cycle/encode_cmd_and_decode_state", |b| {
        b.iter(|| {
            low_cmd_to_datagram(black_box(&cmd), &mut d);
            d.encode(&mut out);
            if let Ok(st) = LowStateDatagram::decode(black_box(&bytes)) {
                datagram_to_low_state(&st, 1000, &cal, &mut s);
            }
            black_box((&out, &s));
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
