//! Helpers shared by the process-level tests and the small test programs in `src/bin/`.
//!
//! The tests start real processes (`env!("CARGO_BIN_EXE_...")`), each on a unique iceoryx2 prefix
//! beginning with `hqt_` (CI removes leftovers of killed runs by that prefix), and run serially.

use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

static SERIAL: Mutex<()> = Mutex::new(());

/// Process tests share the machine's two cores and time-sensitive behaviour: run them one at a time.
pub fn serial() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// A prefix no other test (or parallel CI run) uses.
pub fn unique_prefix(tag: &str) -> String {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    format!("hqt_{tag}_{}_{n}", std::process::id())
}

/// A child that is killed when dropped (so a failing test leaves no process behind).
pub struct ChildGuard(pub Option<Child>);

impl ChildGuard {
    /// Spawn `exe args` with piped stdout, stderr inherited, and `IOX2_LOG_LEVEL=Error`.
    pub fn spawn(exe: &str, args: &[&str]) -> Self {
        let child = Command::new(exe)
            .args(args)
            .env("IOX2_LOG_LEVEL", "Error")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {exe}: {e}"));
        Self(Some(child))
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.0.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// Send a signal.
    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.pid() as i32, sig) };
    }

    /// Wait for exit (up to `timeout`, then kill) and return stdout.
    pub fn finish(mut self, timeout: Duration) -> (Option<i32>, String) {
        let mut child = self.0.take().expect("child");
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                break s.code();
            }
            if start.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let mut out = String::new();
        if let Some(mut s) = child.stdout.take() {
            use std::io::Read;
            let _ = s.read_to_string(&mut out);
        }
        (status, out)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The last line of `out` that parses as a JSON object.
pub fn last_json(out: &str) -> serde_json::Value {
    out.lines()
        .rev()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok().filter(|v| v.is_object()))
        .unwrap_or_else(|| panic!("no JSON object in output:\n{out}"))
}

/// Path of a workspace binary built next to this package's own (the README's test command builds
/// every binary first: `cargo build --workspace --bins`).
pub fn workspace_bin(name: &str) -> String {
    // Test executables live in target/<profile>/deps/, binaries in target/<profile>/.
    let exe = std::env::current_exe().expect("current exe");
    let mut dir = exe.parent().expect("exe dir").to_path_buf();
    if dir.ends_with("deps") {
        dir.pop();
    }
    let p = dir.join(name);
    assert!(p.is_file(), "{} is missing: run `cargo build --workspace --bins` before the tests", p.display());
    p.display().to_string()
}

/// Write `text` to a temporary file named after `tag`; returns its path.
pub fn temp_file(tag: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("hqt_{}_{tag}", std::process::id()));
    std::fs::write(&p, text).expect("write temp file");
    p
}

/// The `HILQR_SUMMARY` object a process printed.
pub fn summary_json(out: &str) -> serde_json::Value {
    out.lines()
        .rev()
        .find_map(|l| l.strip_prefix("HILQR_SUMMARY ").and_then(|j| serde_json::from_str(j).ok()))
        .unwrap_or_else(|| panic!("no HILQR_SUMMARY in output:\n{out}"))
}
