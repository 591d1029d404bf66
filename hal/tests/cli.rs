//! `hal decode`, `hal encode` and `hal --print-config` as a user runs them.
#![allow(clippy::field_reassign_with_default)]

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Duration;

use hal::wire::LowStateDatagram;
use process_tests::{ChildGuard, Output};

fn hal(args: &[&str], stdin: &[u8]) -> Output {
    let mut child = ChildGuard::start(Command::new(env!("CARGO_BIN_EXE_hal")).args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()));
    child.take_stdin().unwrap().write_all(stdin).unwrap(); // closed when dropped here
    child.output(Duration::from_secs(60))
}

fn sample_state() -> [u8; 771] {
    let mut d = LowStateDatagram::default();
    d.tick = 987_654;
    d.imu.quaternion_wxyz = [1.0, 0.0, 0.0, 0.0];
    d.imu.accelerometer = [0.0, 0.0, 9.81];
    d.motors[4].q = 0.9;
    d.motors[4].tau_est = -896;
    d.foot_force = [100, -5, 7, 8];
    d.to_bytes()
}

#[test]
fn decode_prints_one_json_object_from_a_file_or_stdin() {
    let dir = std::env::temp_dir().join(format!("hqt_hal_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("state.bin");
    std::fs::write(&file, sample_state()).unwrap();
    for out in [hal(&["decode", file.to_str().unwrap()], b""), hal(&["decode"], &sample_state())] {
        assert!(out.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8(out.stdout).unwrap();
        assert_eq!(text.trim().lines().count(), 1);
        let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        assert_eq!(v["levelFlag"], 255);
        assert_eq!(v["tick"], 987_654);
        assert_eq!(v["imu"]["quaternion"], serde_json::json!([1.0, 0.0, 0.0, 0.0]));
        assert_eq!(v["imu"]["accelerometer"][2], 9.81);
        let motors = v["motors"].as_array().unwrap();
        assert_eq!(motors.len(), 12);
        for key in ["mode", "q", "dq", "ddq", "tau_est", "temperature"] {
            assert!(motors[0].get(key).is_some(), "motor key {key}");
        }
        assert_eq!(motors[4]["q"], 0.9);
        assert_eq!(motors[4]["tau_est"], -3.5);
        assert_eq!(v["foot_force"], serde_json::json!([100, -5, 7, 8]));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn decode_refuses_wrong_length_and_crc_with_a_clear_message() {
    let out = hal(&["decode"], &sample_state()[..700]);
    assert!(!out.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("700") && err.contains("771"), "{err}");
    let mut bad = sample_state();
    bad[80] ^= 0x01;
    let out = hal(&["decode"], &bad);
    assert!(!out.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("CRC"));
    let out = hal(&["decode", "--ignore-crc"], &bad);
    assert!(out.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("\"crc_ok\":false"));
}

#[test]
fn encode_writes_610_bytes_that_decode_back() {
    let motor = r#"{"q": 0.9, "dq": 0.0, "tau": -0.65, "kp": 5.0, "kd": 1.0}"#;
    let json = format!(r#"{{"motors": [{}]}}"#, [motor; 12].join(","));
    let out = hal(&["encode"], json.as_bytes());
    assert!(out.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.stdout.len(), 610);
    let back = hal(&["decode", "--kind", "cmd"], &out.stdout);
    assert!(back.success());
    let v: serde_json::Value = serde_json::from_slice(&back.stdout).unwrap();
    // −0.65 N·m → trunc(−166.4) = −166 counts → −0.6484375 N·m.
    assert_eq!(v["motors"][7]["tau"], -0.6484375);
    assert_eq!(v["motors"][7]["kp"], 5.0);

    let over = format!(r#"{{"motors": [{}]}}"#, [r#"{"kp": 5000.0}"#; 12].join(","));
    let out = hal(&["encode", "--strict"], over.as_bytes());
    assert!(!out.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("saturated"));
    let out = hal(&["encode"], b"{\"motors\": 3}");
    assert!(!out.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("invalid LowCmd JSON"));
}

#[test]
fn print_config_shows_the_defaults() {
    let out = hal(&["--print-config"], b"");
    assert!(out.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let cfg: hal::HalConfig = toml::from_str(&text).unwrap();
    assert_eq!(cfg, hal::HalConfig::default());
    assert!(text.contains("robot-addr = \"192.168.123.10:8007\""), "{text}");
}

/// A configuration error ends the hal with EX_CONFIG (78), which its systemd unit does not retry
/// (`RestartPreventExitStatus=78`): a bad file fails once and says why, instead of a crash loop
/// until the start limit. Any other failure stays exit 1.
#[test]
fn a_configuration_error_exits_78_and_says_so() {
    let dir = std::env::temp_dir().join(format!("hqt_hal_cfg_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_value = dir.join("rate.toml");
    std::fs::write(&bad_value, "rate-hz = 5.0\n").unwrap();
    let unknown_key = dir.join("key.toml");
    std::fs::write(&unknown_key, "rate-hzz = 500.0\n").unwrap();
    for file in [&bad_value, &unknown_key] {
        let out = hal(&["--config", file.to_str().unwrap(), "--dry-run"], b"");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.code(), Some(i32::from(msgs::process::EXIT_CONFIG)), "{}: {err}", file.display());
        assert!(err.contains("configuration error"), "{err}");
    }
    let out = hal(&["decode", dir.join("missing.bin").to_str().unwrap()], b"");
    assert_eq!(out.code(), Some(1), "a missing input file is not a configuration error");
    let _ = std::fs::remove_dir_all(&dir);
}
