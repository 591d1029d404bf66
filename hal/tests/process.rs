//! Process-level tests: the real `hal` binary between a fake A1 on 127.0.0.1 (`hal::fake_robot`,
//! which checks every command's length and CRC) and a LowCmd feeder process.
//!
//! Timing bounds are the protocol's (50 ms timeouts, ≥ 100 ms shutdown tail). A shared 2-core CI
//! machine can stall any process for a few ms; where a bound is asserted, the longest gap the fake
//! robot saw in its packet stream over the same interval is added, so a stalled machine does not
//! fail the test but a wrong timeout does.

mod common;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use common::*;
use hal::fake_robot::{FakeRobot, Reply};
use hal::safety::CommandKind;
use hal::wire::remote::keys;
use msgs::{Bus, LowState, OperatorCommand};

const MS: Duration = Duration::from_millis(1);
const TIMEOUT: Duration = Duration::from_millis(50);

/// Receive LowStates for `d`, recording (robot_time_ns, motor 0 q).
fn pump(sub: &mut msgs::TopicSubscriber<LowState>, d: Duration, seen: &mut Vec<(u64, f64)>) {
    let end = Instant::now() + d;
    while Instant::now() < end {
        while let Ok(Some(s)) = sub.receive() {
            seen.push((s.robot_time_ns, s.motors[0].q));
        }
        std::thread::sleep(2 * MS);
    }
}

fn exit_counters(lines: &[String]) -> serde_json::Value {
    let last = lines.iter().rev().find(|l| l.contains("hal_exit")).expect("exit summary line");
    serde_json::from_str::<serde_json::Value>(last).expect("JSON")["counters"].clone()
}

#[test]
fn passive_before_first_state_bad_datagrams_ignored_and_damping_tail_on_sigterm() {
    let _serial = serial();
    let prefix = Prefix::new();
    // The first state's tick is 0.5 s before the 32-bit wrap: the wrap happens while states flow.
    let robot = FakeRobot::start(u32::MAX - 500_000, false).unwrap();
    let bus = Bus::new(&prefix.0, "test").unwrap();
    let mut states = bus.subscriber::<LowState>(64).unwrap();
    let _commander = start_commander(&prefix);
    let mut hal = start_hal(&prefix, &robot, &[]);

    // 1. The robot stays silent: with active commands on the bus, only passive packets go out.
    std::thread::sleep(Duration::from_millis(300));
    let silent = robot.log();
    assert!(silent.len() > 100, "hal sends while waiting for the first state ({} packets)", silent.len());
    assert!(silent.iter().all(|r| r.kind == CommandKind::Passive), "non-passive before the first state: {:?}", silent.iter().find(|r| r.kind != CommandKind::Passive));

    // 2. The robot answers: the feeder's commands go out.
    let t_answer = Instant::now();
    robot.shared().answering.store(true, Ordering::SeqCst);
    let mut seen = Vec::new();
    pump(&mut states, Duration::from_millis(300), &mut seen);
    assert!(wait_kind(&robot, CommandKind::Active, t_answer, Duration::from_secs(2)).is_some(), "no forwarded command; stderr:\n{}", hal.stderr_text());
    let first_reply = robot.log().iter().find(|r| r.reply == Reply::Valid).map(|r| r.at).unwrap();
    let before_first: Vec<_> = robot.log().into_iter().filter(|r| r.at < first_reply).collect();
    assert!(before_first.iter().all(|r| r.kind == CommandKind::Passive));

    // 3. Bad-CRC and short replies for a while: counted and dropped, the loop goes on.
    robot.shared().bad_crc_every.store(7, Ordering::SeqCst);
    robot.shared().short_every.store(11, Ordering::SeqCst);
    pump(&mut states, Duration::from_millis(400), &mut seen);
    robot.shared().bad_crc_every.store(0, Ordering::SeqCst);
    robot.shared().short_every.store(0, Ordering::SeqCst);
    let t_clean = Instant::now();
    pump(&mut states, Duration::from_millis(300), &mut seen);
    assert!(wait_kind(&robot, CommandKind::Active, t_clean, Duration::from_secs(1)).is_some(), "still forwarding after bad datagrams");
    let sent_bad_crc = robot.shared().counters.sent_bad_crc.load(Ordering::SeqCst);
    let sent_short = robot.shared().counters.sent_short.load(Ordering::SeqCst);
    assert!(sent_bad_crc > 10 && sent_short > 5, "{sent_bad_crc} {sent_short}");

    // 4. SIGTERM: damping for at least 100 ms, then a clean exit.
    let t_term = Instant::now();
    hal.terminate();
    let (ok, lines) = hal.wait_exit(Duration::from_secs(5));
    assert!(ok, "hal exit status; stderr:\n{}", hal.stderr_text());
    std::thread::sleep(Duration::from_millis(20));
    let log = robot.log();
    let tail: Vec<_> = log.iter().filter(|r| r.at >= t_term).collect();
    let first_damp = tail.iter().position(|r| r.kind == CommandKind::Damping).expect("damping after SIGTERM");
    assert!(tail[first_damp..].iter().all(|r| r.kind == CommandKind::Damping), "only damping once the tail started");
    let span = tail.last().unwrap().at - tail[first_damp].at;
    assert!(span >= Duration::from_millis(100), "damping tail {span:?}");

    // Every datagram hal sent was 610 bytes with a good CRC.
    let c = &robot.shared().counters;
    assert_eq!((c.bad_length.load(Ordering::SeqCst), c.bad_crc.load(Ordering::SeqCst)), (0, 0));

    // hal counted exactly the bad datagrams the robot sent, and published none of them.
    let counters = exit_counters(&lines);
    assert_eq!(counters["bad_crc"], sent_bad_crc, "{counters}");
    assert_eq!(counters["bad_length"], sent_short, "{counters}");
    assert!(seen.len() > 200, "{} states", seen.len());
    assert!(seen.iter().all(|&(_, q)| q != 99.0), "a bad-CRC state was published");
    // robot_time_ns is the unwrapped tick: strictly increasing across the 32-bit wrap.
    assert!(seen.windows(2).all(|w| w[1].0 > w[0].0), "robot time not increasing");
    let wrap_ns = (1u64 << 32) * 1000;
    assert!(seen.first().unwrap().0 < wrap_ns && seen.last().unwrap().0 > wrap_ns, "{:?} .. {:?}", seen.first(), seen.last());
    println!("tail {span:?}; bad crc {sent_bad_crc}, short {sent_short}; states {}", seen.len());
}

#[test]
fn damping_within_50ms_of_losing_states_or_the_command_feeder() {
    let _serial = serial();
    let prefix = Prefix::new();
    let robot = FakeRobot::start(1000, true).unwrap();
    let mut commander = start_commander(&prefix);
    let mut hal = start_hal(&prefix, &robot, &[]);
    let t0 = Instant::now();
    assert!(wait_kind(&robot, CommandKind::Active, t0, Duration::from_secs(5)).is_some(), "no forwarding; stderr:\n{}", hal.stderr_text());
    std::thread::sleep(Duration::from_millis(200));

    // States stop (the robot goes silent): damping after the state timeout.
    let t_silent = Instant::now();
    robot.shared().answering.store(false, Ordering::SeqCst);
    let damp = wait_kind(&robot, CommandKind::Damping, t_silent, Duration::from_secs(2)).expect("damping on state loss");
    let log = robot.log();
    let gap = damp.at - t_silent;
    let allowance = 5 * MS + max_gap(&log, t_silent, damp.at);
    assert!(gap <= TIMEOUT + allowance, "state loss → damping took {gap:?} (allowance {allowance:?})");
    // And not earlier than the timeout: the last state reached hal at most a period or two before
    // the robot went silent, so damping comes ≥ 50 ms − 5 ms after that (a 30 ms timeout fails).
    assert!(gap >= TIMEOUT - 5 * MS, "state loss → damping after only {gap:?}: earlier than the 50 ms state timeout");
    // States return: not latched, the feeder's commands go out again.
    let t_back = Instant::now();
    robot.shared().answering.store(true, Ordering::SeqCst);
    assert!(wait_kind(&robot, CommandKind::Active, t_back, Duration::from_secs(2)).is_some(), "no recovery after states returned");
    std::thread::sleep(Duration::from_millis(200));

    // The feeder is killed: the last fresh command is held for at most 50 ms, then damping.
    let t_kill = Instant::now();
    commander.child.kill();
    let damp2 = wait_kind(&robot, CommandKind::Damping, t_kill, Duration::from_secs(2)).expect("damping after the feeder died");
    std::thread::sleep(Duration::from_millis(100));
    let log = robot.log();
    // The last command that differed from its predecessor is the feeder's last sample.
    let active: Vec<_> = log.iter().filter(|r| r.at < damp2.at && r.kind == CommandKind::Active).collect();
    let last_new = active.windows(2).rev().find(|w| w[1].motors[0].tau != w[0].motors[0].tau).map(|w| w[1].at).unwrap();
    let hold = damp2.at - last_new;
    let allowance = 5 * MS + max_gap(&log, last_new, damp2.at);
    assert!(hold <= TIMEOUT + allowance, "feeder death → damping took {hold:?} after its last command (allowance {allowance:?})");
    assert!(hold >= Duration::from_millis(30), "damped after {hold:?}: earlier than the 50 ms command timeout");
    assert!(log.iter().filter(|r| r.at > damp2.at).all(|r| r.kind == CommandKind::Damping), "damping held");

    hal.terminate();
    let (ok, _) = hal.wait_exit(Duration::from_secs(5));
    assert!(ok);
    println!("state loss → damping {gap:?}; feeder death → damping {hold:?} after its last command");
}

#[test]
fn estop_and_power_protect_latch_until_an_operator_reset() {
    let _serial = serial();
    let prefix = Prefix::new();
    let robot = FakeRobot::start(0, true).unwrap();
    let bus = Bus::new(&prefix.0, "test_operator").unwrap();
    let mut operator = bus.publisher::<OperatorCommand>().unwrap();
    let _commander = start_commander(&prefix);
    let mut hal = start_hal(&prefix, &robot, &[]);
    let wait = |kind, since| wait_kind(&robot, kind, since, Duration::from_secs(2));
    assert!(wait(CommandKind::Active, Instant::now()).is_some(), "stderr:\n{}", hal.stderr_text());
    let reset = |op: &mut msgs::TopicPublisher<OperatorCommand>| op.publish_with(|c| c.mode = msgs::OperatorMode::Reset as u8).unwrap();

    // Remote e-stop (L2 + B), released after 30 ms: damping stays.
    let t = Instant::now();
    robot.shared().remote_keys.store(keys::L2 | keys::B, Ordering::SeqCst);
    let d = wait(CommandKind::Damping, t).expect("remote e-stop");
    std::thread::sleep(30 * MS);
    robot.shared().remote_keys.store(0, Ordering::SeqCst);
    std::thread::sleep(Duration::from_millis(200));
    let log = robot.log();
    assert!(log.iter().filter(|r| r.at >= d.at).all(|r| r.kind == CommandKind::Damping), "e-stop latched");
    let t = Instant::now();
    reset(&mut operator);
    assert!(wait(CommandKind::Active, t).is_some(), "reset re-enables forwarding");

    // Operator e-stop.
    let t = Instant::now();
    operator.publish_with(|c| c.mode = msgs::OperatorMode::EStop as u8).unwrap();
    let d = wait(CommandKind::Damping, t).expect("operator e-stop");
    std::thread::sleep(Duration::from_millis(150));
    assert!(robot.log().iter().filter(|r| r.at >= d.at).all(|r| r.kind == CommandKind::Damping), "operator e-stop latched");
    let t = Instant::now();
    reset(&mut operator);
    assert!(wait(CommandKind::Active, t).is_some());

    // PowerProtect: 12 joints × 20 N·m × 10 rad/s = 2400 W > 1000 W.
    let t = Instant::now();
    robot.shared().tau_est_counts.store(20 * 256, Ordering::SeqCst);
    robot.shared().dq_mrad_s.store(10_000, Ordering::SeqCst);
    let d = wait(CommandKind::Damping, t).expect("power protect");
    robot.shared().tau_est_counts.store(0, Ordering::SeqCst);
    robot.shared().dq_mrad_s.store(0, Ordering::SeqCst);
    std::thread::sleep(Duration::from_millis(200));
    assert!(robot.log().iter().filter(|r| r.at >= d.at).all(|r| r.kind == CommandKind::Damping), "power trip latched");
    let t = Instant::now();
    reset(&mut operator);
    assert!(wait(CommandKind::Active, t).is_some());

    hal.terminate();
    let (ok, lines) = hal.wait_exit(Duration::from_secs(5));
    assert!(ok);
    assert_eq!(exit_counters(&lines)["trips"], 3);
}

#[test]
fn dry_run_never_sends() {
    let _serial = serial();
    let prefix = Prefix::new();
    let robot = FakeRobot::start(0, true).unwrap();
    let mut hal = start_hal(&prefix, &robot, &["--dry-run"]);
    std::thread::sleep(Duration::from_millis(300));
    hal.terminate();
    let (ok, lines) = hal.wait_exit(Duration::from_secs(5));
    assert!(ok);
    assert_eq!(robot.shared().counters.received.load(Ordering::SeqCst), 0);
    let c = exit_counters(&lines);
    assert_eq!(c["sent"], 0);
    assert!(c["cycles"].as_u64().unwrap() > 100, "{c}");
    assert!(hal.stderr_text().contains("dry-run"), "dry-run logs what it would send");
}
