//! Helpers of the process-level tests: start the real `hal` binary and the LowCmd feeder, wait
//! on the fake robot's command log, clean up. Everything runs on 127.0.0.1 with ephemeral ports.

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hal::fake_robot::{CommandRecord, FakeRobot};
use hal::safety::CommandKind;
use process_tests::ChildGuard;

static COUNTER: AtomicUsize = AtomicUsize::new(0);
static SERIAL: Mutex<()> = Mutex::new(());

/// The process tests share two cores with the rest of CI: run them one at a time.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A unique iceoryx2 prefix for this test; its /dev/shm files are removed on drop.
pub struct Prefix(pub String);

impl Prefix {
    pub fn new() -> Self {
        Self(format!("hqt_hal_{}_{}", std::process::id(), COUNTER.fetch_add(1, Ordering::SeqCst)))
    }
}

impl Drop for Prefix {
    fn drop(&mut self) {
        if let Ok(dir) = std::fs::read_dir("/dev/shm") {
            for e in dir.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.0) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// A child process (killed on drop by its [`ChildGuard`]), with its stdout lines on a channel and
/// stderr kept.
pub struct Proc {
    pub child: ChildGuard,
    pub stdout: Receiver<String>,
    pub stderr: Arc<Mutex<String>>,
}

impl Proc {
    fn spawn(mut cmd: Command) -> Self {
        let mut child = ChildGuard::start(cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()));
        let (tx, stdout) = channel();
        let out = child.take_stdout().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let err = child.take_stderr().unwrap();
        let sink = Arc::clone(&stderr);
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                if let Ok(mut s) = sink.lock() {
                    s.push_str(&line);
                    s.push('\n');
                }
            }
        });
        Self { child, stdout, stderr }
    }

    /// Wait for a stdout line containing `needle`.
    pub fn wait_line(&self, needle: &str, timeout: Duration) -> String {
        let end = Instant::now() + timeout;
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            match self.stdout.recv_timeout(left) {
                Ok(l) if l.contains(needle) => return l,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        panic!("no line with `{needle}` within {timeout:?}; stderr:\n{}", self.stderr_text());
    }

    pub fn stderr_text(&self) -> String {
        self.stderr.lock().map(|s| s.clone()).unwrap_or_default()
    }

    /// Send SIGTERM.
    pub fn terminate(&self) {
        self.child.signal(libc::SIGTERM);
    }

    /// Wait for the exit (panics after `timeout`); returns success and the remaining stdout.
    pub fn wait_exit(&mut self, timeout: Duration) -> (bool, Vec<String>) {
        let end = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait() {
                std::thread::sleep(Duration::from_millis(50)); // let the reader threads finish
                return (status.success(), self.stdout.try_iter().collect());
            }
            if Instant::now() > end {
                panic!("process did not exit within {timeout:?}; stderr:\n{}", self.stderr_text());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Start `hal run` against the fake robot.
pub fn start_hal(prefix: &Prefix, robot: &FakeRobot, extra: &[&str]) -> Proc {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hal"));
    cmd.args(["run", "--prefix", &prefix.0, "--robot-addr", &robot.addr().to_string(), "--local-addr", "127.0.0.1:0"]);
    cmd.args(["--rate-hz", "1000", "--log-level", "info", "--print-local-addr"]);
    cmd.args(extra);
    let p = Proc::spawn(cmd);
    p.wait_line("local_addr", Duration::from_secs(20));
    p
}

/// Start the LowCmd feeder at 1 kHz.
pub fn start_commander(prefix: &Prefix) -> Proc {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hal_test_commander"));
    cmd.args(["--prefix", &prefix.0, "--rate-hz", "1000"]);
    let p = Proc::spawn(cmd);
    p.wait_line("ready", Duration::from_secs(20));
    p
}

/// First record at or after `since` of kind `kind`, waiting up to `timeout`.
pub fn wait_kind(robot: &FakeRobot, kind: CommandKind, since: Instant, timeout: Duration) -> Option<CommandRecord> {
    let end = Instant::now() + timeout;
    loop {
        if let Some(r) = robot.log().into_iter().find(|r| r.at >= since && r.kind == kind) {
            return Some(r);
        }
        if Instant::now() > end {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Longest gap between consecutive records in [from, to].
pub fn max_gap(log: &[CommandRecord], from: Instant, to: Instant) -> Duration {
    let times: Vec<Instant> = log.iter().map(|r| r.at).filter(|&t| t >= from && t <= to).collect();
    times.windows(2).map(|w| w[1] - w[0]).max().unwrap_or_default()
}

/// Kinds of the records in [from, to), for messages.
pub fn kinds_between(log: &[CommandRecord], from: Instant, to: Instant) -> Vec<CommandKind> {
    log.iter().filter(|r| r.at >= from && r.at < to).map(|r| r.kind).collect()
}
