//! sim_bridge and a command-writing process (`sim_commander`), both real processes on a private
//! iceoryx2 prefix. The commander is killed; sim_bridge must damp the joints:
//! - real-time clock: 50 ms (wall clock) after the last valid LowCmd, not earlier, and not much
//!   later (the upper bound, +50 ms, allows for scheduling on a loaded 2-core machine);
//! - lock-step clock: robot time freezes while no answer comes, then the liveness watchdog fires
//!   and the simulation advances in real time with damping.
//!
//! The commander also sends an invalid LowCmd now and then: the bridge counts it in LoopStats.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use msgs::{monotonic_ns, Bus, LoopStats, LowCmd, LowState};
use process_tests::ChildGuard;
use robot::wire::{MODE_DAMPING, MODE_SERVO};

/// Start `exe --prefix <prefix> extra…`; the guard kills it when the test ends, however it ends.
fn spawn(exe: &str, prefix: &str, extra: &[&str]) -> ChildGuard {
    ChildGuard::start(
        Command::new(exe).arg("--prefix").arg(prefix).args(extra).env("HILQR_LOG", "warn").stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::inherit()),
    )
}

fn config_file(prefix: &str, body: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bridge.toml");
    std::fs::File::create(&path).unwrap().write_all(body.as_bytes()).unwrap();
    path
}

/// What the observer saw of one LowState.
#[derive(Clone, Copy, Debug)]
struct Seen {
    stamp_ns: u64,
    robot_ns: u64,
    damping: bool,
}

struct Observer {
    states: msgs::TopicSubscriber<LowState>,
    cmds: msgs::TopicSubscriber<LowCmd>,
    stats: msgs::TopicSubscriber<LoopStats>,
    seen: Vec<Seen>,
    /// Send stamp of the newest valid LowCmd seen.
    last_cmd_stamp_ns: u64,
    cmd_stamps: Vec<(u64, u64)>,
    invalid_reported: u64,
    _bus: Bus,
}

impl Observer {
    fn new(prefix: &str) -> Self {
        let bus = Bus::new(prefix, "test_observer").unwrap();
        Self {
            states: bus.subscriber::<LowState>(64).unwrap(),
            cmds: bus.subscriber::<LowCmd>(64).unwrap(),
            stats: bus.subscriber::<LoopStats>(64).unwrap(),
            seen: Vec::new(),
            last_cmd_stamp_ns: 0,
            cmd_stamps: Vec::new(),
            invalid_reported: 0,
            _bus: bus,
        }
    }

    fn poll(&mut self) {
        while let Ok(Some(s)) = self.states.receive() {
            let mode = s.motors[0].motor_mode;
            assert!(mode == MODE_SERVO || mode == MODE_DAMPING);
            self.seen.push(Seen { stamp_ns: s.header.stamp_ns, robot_ns: s.robot_time_ns, damping: mode == MODE_DAMPING });
        }
        // Only valid commands refresh the bridge's timeout (the commander poisons some).
        while let Ok(Some(c)) = self.cmds.receive() {
            self.last_cmd_stamp_ns = self.last_cmd_stamp_ns.max(c.header.stamp_ns);
            self.cmd_stamps.push((c.robot_time_ns, c.header.stamp_ns));
        }
        while let Ok(Some(s)) = self.stats.receive() {
            if s.process_name() == "sim_bridge" {
                self.invalid_reported += s.invalid_inputs;
            }
        }
    }

    /// Polls until `done` or the timeout.
    fn until(&mut self, timeout: Duration, mut done: impl FnMut(&Self) -> bool) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            self.poll();
            if done(self) {
                return true;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        false
    }

    fn servo_count(&self) -> usize {
        self.seen.iter().filter(|s| !s.damping).count()
    }
}

fn stop(bridge: ChildGuard) -> String {
    // SIGTERM: a clean shutdown that prints the summary line.
    bridge.stop(libc::SIGTERM, Duration::from_secs(10)).1
}

#[test]
fn real_time_bridge_damps_50_ms_after_the_commander_is_killed() {
    let prefix = format!("hqt_simbr_rt_{}", std::process::id());
    let cfg = config_file(&prefix, "clock = \"real-time\"\nstats-period-ms = 200.0\ncommand-timeout-ms = 50.0\n");
    let mut obs = Observer::new(&prefix);
    let bridge = spawn(env!("CARGO_BIN_EXE_sim_bridge"), &prefix, &["--config", cfg.to_str().unwrap()]);
    let commander = spawn(env!("CARGO_BIN_EXE_sim_commander"), &prefix, &["--invalid-every", "100"]);
    assert!(obs.until(Duration::from_secs(20), |o| o.servo_count() > 600 && o.invalid_reported > 0), "commanded LowStates and counted invalid commands");
    // Real time: robot time keeps pace with the wall clock while commanded.
    let servo: Vec<Seen> = obs.seen.iter().filter(|s| !s.damping).copied().collect();
    let (a, b) = (servo[servo.len() - 500], servo[servo.len() - 1]);
    let ratio = (b.robot_ns - a.robot_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
    assert!(ratio > 0.8 && ratio < 1.05, "robot time / wall time = {ratio}");

    drop(commander); // SIGKILL
    let killed_at = monotonic_ns();
    let n_before = obs.seen.len();
    assert!(obs.until(Duration::from_secs(5), |o| o.seen[n_before..].iter().filter(|s| s.damping).count() > 100), "damping after the kill");
    let last_cmd = obs.last_cmd_stamp_ns;
    // (A commander descheduled for > 50 ms while alive is rightly damped too: look after its
    // last valid command.)
    let first_damped = obs.seen[n_before..].iter().find(|s| s.damping && s.stamp_ns > last_cmd).copied().unwrap();
    assert!(last_cmd <= killed_at);
    let delay_ms = (first_damped.stamp_ns - last_cmd) as f64 * 1e-6;
    eprintln!("real time: damped {delay_ms:.1} ms after the last LowCmd; robot/wall time {ratio:.3}");
    assert!(delay_ms >= 50.0, "damped only {delay_ms} ms after the last command");
    assert!(delay_ms <= 50.0 + 50.0, "damped {delay_ms} ms after the last command (50 ms + 50 ms scheduling slack)");
    // Damped ticks keep real time too.
    let damped: Vec<Seen> = obs.seen[n_before..].iter().filter(|s| s.damping).copied().collect();
    let (a, b) = (damped[0], damped[damped.len() - 1]);
    assert!((b.robot_ns - a.robot_ns) as f64 > 0.8 * (b.stamp_ns - a.stamp_ns) as f64);
    let summary = stop(bridge);
    let _ = std::fs::remove_dir_all(cfg.parent().unwrap());
    assert!(summary.contains("HILQR_SUMMARY") && summary.contains("\"damping_ticks\""), "{summary}");
}

#[test]
fn lock_step_bridge_waits_for_answers_then_its_watchdog_damps() {
    let prefix = format!("hqt_simbr_ls_{}", std::process::id());
    let cfg = config_file(&prefix, "clock = \"lock-step\"\nliveness-timeout-ms = 150.0\nstats-period-ms = 200.0\n");
    let mut obs = Observer::new(&prefix);
    let bridge = spawn(env!("CARGO_BIN_EXE_sim_bridge"), &prefix, &["--config", cfg.to_str().unwrap()]);
    let commander = spawn(env!("CARGO_BIN_EXE_sim_commander"), &prefix, &[]);
    assert!(obs.until(Duration::from_secs(20), |o| o.servo_count() > 600), "lock-step ticks answered by the commander");
    // Lock-step: every commanded LowState at robot time T + 1 ms was published after the LowCmd
    // answering T was sent.
    let mut checked = 0;
    for s in obs.seen.iter().filter(|s| !s.damping) {
        if let Some(&(_, cmd_stamp)) = obs.cmd_stamps.iter().find(|(t, _)| *t + 1_000_000 == s.robot_ns) {
            assert!(cmd_stamp <= s.stamp_ns, "LowState at {} ns published before the answer to the previous tick", s.robot_ns);
            checked += 1;
        }
    }
    assert!(checked > 100, "pairs checked: {checked}");

    drop(commander); // SIGKILL
    let n_before = obs.seen.len();
    assert!(obs.until(Duration::from_secs(5), |o| o.seen[n_before..].iter().filter(|s| s.damping).count() > 100), "damping after the kill");
    let first = obs.seen.iter().position(|s| s.damping && s.stamp_ns > obs.last_cmd_stamp_ns).unwrap();
    let (last_servo, first_damped) = (obs.seen[first - 1], obs.seen[first]);
    assert!(!last_servo.damping);
    assert_eq!(first_damped.robot_ns, last_servo.robot_ns + 1_000_000, "robot time frozen while waiting");
    let delay_ms = (first_damped.stamp_ns - obs.last_cmd_stamp_ns) as f64 * 1e-6;
    eprintln!("lock-step: watchdog damped {delay_ms:.1} ms after the last LowCmd");
    assert!((150.0..=150.0 + 50.0).contains(&delay_ms), "watchdog fired {delay_ms} ms after the last command (150 ms timeout)");
    // Then the simulation advances with damping in real time.
    let damped: Vec<Seen> = obs.seen[first..].to_vec();
    assert!(damped.iter().all(|s| s.damping));
    let (a, b) = (damped[0], damped[damped.len() - 1]);
    let ratio = (b.robot_ns - a.robot_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
    assert!(ratio > 0.8 && ratio < 1.05, "damped robot time / wall time = {ratio}");
    let summary = stop(bridge);
    let _ = std::fs::remove_dir_all(cfg.parent().unwrap());
    assert!(summary.contains("HILQR_SUMMARY"), "{summary}");
}

/// A lock-step run must not depend on how fast its controller starts: before the first answer
/// the bridge waits (up to `startup-timeout-ms`, not the shorter liveness timeout), so a
/// commander that takes 300 ms to answer its first state costs no damped tick beyond the first,
/// which no controller can answer. (Before
/// this rule the bridge advanced damped in real time until the first command, and a loaded
/// machine gave the same scenario a different start: seen on the hilqr_walk stack, 2 against 4
/// damped ticks, and one 1.5 m/s push trial that fell in one run and not in the other.)
#[test]
fn lock_step_bridge_waits_for_a_slow_starting_controller_without_damping() {
    // The liveness timeout (100 ms) is shorter than the commander's start (300 ms).
    run_with_a_slow_starting_commander("late", "liveness-timeout-ms = 100.0\n", |_| {});
}

/// The first tick of a lock-step run is one damped tick however late the bridge wakes for it.
/// It used to go through the real-time pacer, which runs the ticks that fell due during a late
/// wake-up back to back: on a loaded machine a run started with 2-3 damped ticks instead of 1,
/// and a Table II trial (1.0 m/s at 0.801 s, hilqr_walk, 2026-12-25) fell in one run and not in
/// the other. Here the bridge is stopped and continued (SIGSTOP/SIGCONT, 4 ms of every 4.5 ms)
/// through its start, so that it wakes late for that tick.
#[test]
fn lock_step_bridge_starts_with_one_damped_tick_when_it_wakes_late() {
    run_with_a_slow_starting_commander("slow", "", |bridge| {
        let pid = bridge.pid().expect("bridge pid") as libc::pid_t;
        let until = Instant::now() + Duration::from_millis(1500);
        while Instant::now() < until {
            // SAFETY: signals to our own child, which the guard still owns (its pid is not reused).
            unsafe { libc::kill(pid, libc::SIGSTOP) };
            std::thread::sleep(Duration::from_millis(4));
            unsafe { libc::kill(pid, libc::SIGCONT) };
            std::thread::sleep(Duration::from_micros(500));
        }
        unsafe { libc::kill(pid, libc::SIGCONT) };
    });
}

/// A lock-step bridge (config lines `extra_config`) started 300 ms after a commander that
/// answers its first state 300 ms late; `meanwhile` acts on the bridge right after its start.
/// The run must have exactly one damped tick, the first.
fn run_with_a_slow_starting_commander(name: &str, extra_config: &str, meanwhile: impl FnOnce(&ChildGuard)) {
    let prefix = format!("hqt_simbr_{name}_{}", std::process::id());
    let cfg = config_file(&prefix, &format!("clock = \"lock-step\"\n{extra_config}stats-period-ms = 200.0\n"));
    let mut obs = Observer::new(&prefix);
    let commander = spawn(env!("CARGO_BIN_EXE_sim_commander"), &prefix, &["--first-answer-delay-ms", "300"]);
    std::thread::sleep(Duration::from_millis(300));
    let bridge = spawn(env!("CARGO_BIN_EXE_sim_bridge"), &prefix, &["--config", cfg.to_str().unwrap()]);
    meanwhile(&bridge);
    assert!(obs.until(Duration::from_secs(20), |o| o.servo_count() > 200), "ticks answered by the commander");
    drop(commander);
    let summary = stop(bridge);
    let _ = std::fs::remove_dir_all(cfg.parent().unwrap());
    let damped: Vec<u64> = obs.seen.iter().filter(|s| s.damping).map(|s| s.robot_ns).collect();
    assert!(damped.iter().all(|&t| t <= 1_000_000), "damped ticks at robot times (ns) {damped:?}");
    assert!(summary.contains("\"damping_ticks\":1,"), "{summary}");
}

/// The start-up wait is bounded: with no controller at all, a lock-step bridge advances damped
/// in real time once `startup-timeout-ms` has passed, as the liveness watchdog does later on.
#[test]
fn lock_step_bridge_without_a_controller_damps_after_the_startup_timeout() {
    let prefix = format!("hqt_simbr_nocmd_{}", std::process::id());
    let cfg = config_file(&prefix, "clock = \"lock-step\"\nstartup-timeout-ms = 300.0\nstats-period-ms = 200.0\n");
    let mut obs = Observer::new(&prefix);
    let start = std::time::Instant::now();
    let bridge = spawn(env!("CARGO_BIN_EXE_sim_bridge"), &prefix, &["--config", cfg.to_str().unwrap()]);
    assert!(obs.until(Duration::from_secs(10), |o| o.seen.len() > 100), "the bridge advanced without a controller");
    assert!(start.elapsed() >= Duration::from_millis(300), "advanced before the start-up timeout");
    let summary = stop(bridge);
    let _ = std::fs::remove_dir_all(cfg.parent().unwrap());
    assert!(obs.seen.iter().all(|s| s.damping), "every tick without a controller is damped");
    assert!(summary.contains("HILQR_SUMMARY"), "{summary}");
}
