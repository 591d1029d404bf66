//! `launch damp` (the hal unit's ExecStopPost=): the hal's damping datagram, to the robot address,
//! at 500 Hz for the time asked.

use std::net::UdpSocket;
use std::process::Command;
use std::time::Duration;

#[test]
fn launch_damp_sends_the_hals_damping_datagram_for_the_time_asked() {
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    robot.set_read_timeout(Some(Duration::from_millis(500))).unwrap();
    let addr = robot.local_addr().unwrap().to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_launch")).args(["damp", "--robot-addr", &addr, "--local-addr", "127.0.0.1:0", "--for-s", "0.2"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let want = hal::safety::damping_datagram(3.0).to_bytes();
    let mut buf = [0u8; 2048];
    let mut n = 0;
    while let Ok(len) = robot.recv(&mut buf) {
        assert_eq!(&buf[..len], &want[..], "not the hal's damping datagram");
        n += 1;
        robot.set_read_timeout(Some(Duration::from_millis(50))).unwrap();
    }
    // 0.2 s at one datagram per 2 ms: 100 nominal; sleeps only make it fewer.
    assert!((30..=101).contains(&n), "{n} datagrams in 0.2 s");
}
