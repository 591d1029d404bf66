//! Helpers shared by the process-level tests and the small test programs in `src/bin/`.
//!
//! The tests start real processes (`env!("CARGO_BIN_EXE_...")`), each on a unique iceoryx2 prefix
//! beginning with `hqt_` (CI removes leftovers of killed runs by that prefix), and run serially.

use std::io::Read;
use std::process::{Child, ChildStderr, ChildStdin, ChildStdout, Command, ExitStatus, Stdio};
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

/// The one child-process guard of the workspace's tests: a child that is killed (SIGKILL) and
/// reaped when the guard is dropped, so a failing test leaves no process behind. Every test that
/// starts processes uses it (the crates' own tests through a dev-dependency on this package).
///
/// Signals go only to the guarded child's own pid while it has not been reaped (a reaped pid may
/// already belong to another process); never to pid 0 or a negative pid (the process group).
pub struct ChildGuard {
    child: Option<Child>,
    /// Set once the exit status has been collected (after that the pid must not be signalled).
    reaped: bool,
}

impl ChildGuard {
    /// Spawn `exe args` with piped stdout, stderr inherited, and `IOX2_LOG_LEVEL=Error`.
    pub fn spawn(exe: &str, args: &[&str]) -> Self {
        let mut cmd = Command::new(exe);
        cmd.args(args).stdout(Stdio::piped()).stderr(Stdio::inherit());
        Self::start(&mut cmd)
    }

    /// Spawn a command configured by the caller (pipes, environment); `IOX2_LOG_LEVEL` defaults to
    /// `Error` unless the command sets it.
    pub fn start(cmd: &mut Command) -> Self {
        if !cmd.get_envs().any(|(k, _)| k == "IOX2_LOG_LEVEL") {
            cmd.env("IOX2_LOG_LEVEL", "Error");
        }
        let child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {:?}: {e}", cmd.get_program()));
        Self { child: Some(child), reaped: false }
    }

    /// Guard a child spawned elsewhere (its environment and pipes as configured there).
    pub fn adopt(child: Child) -> Self {
        Self { child: Some(child), reaped: false }
    }

    /// Process id (`None` once the guard has let go of the child).
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    /// The pid that may be signalled: the child's, while it is not reaped, and only if positive.
    fn signallable_pid(&self) -> Option<libc::pid_t> {
        if self.reaped {
            return None;
        }
        self.pid().and_then(|p| libc::pid_t::try_from(p).ok()).filter(|&p| p > 0)
    }

    /// Send `sig` to the child; returns whether a signal was sent (false after the child has been
    /// reaped or released: then nothing is signalled).
    pub fn signal(&self, sig: i32) -> bool {
        match self.signallable_pid() {
            // SAFETY: kill(2) on our own, not yet reaped child's pid (> 0, so never a process group).
            Some(pid) => unsafe { libc::kill(pid, sig) == 0 },
            None => false,
        }
    }

    /// Exit status if the child has exited (reaping it), else `None`.
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        let c = self.child.as_mut()?;
        let st = c.try_wait().expect("try_wait");
        self.reaped |= st.is_some();
        st
    }

    /// Wait up to `timeout` for the exit; `None` if the child is still running.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let start = Instant::now();
        loop {
            if let Some(s) = self.try_wait() {
                return Some(s);
            }
            if start.elapsed() > timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// SIGKILL the child and reap it.
    pub fn kill(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
            self.reaped = true;
        }
    }

    /// The child's stdin pipe, if it was configured as piped and not taken yet.
    pub fn take_stdin(&mut self) -> Option<ChildStdin> {
        self.child.as_mut()?.stdin.take()
    }

    /// The child's stdout pipe, if it was configured as piped and not taken yet.
    pub fn take_stdout(&mut self) -> Option<ChildStdout> {
        self.child.as_mut()?.stdout.take()
    }

    /// The child's stderr pipe, if it was configured as piped and not taken yet.
    pub fn take_stderr(&mut self) -> Option<ChildStderr> {
        self.child.as_mut()?.stderr.take()
    }

    /// Wait for the exit (up to `timeout`, then SIGKILL) while reading its piped stdout and stderr;
    /// returns the exit status (`None` if it had to be killed) and what it wrote.
    pub fn output(mut self, timeout: Duration) -> Output {
        fn drain<R: Read + Send + 'static>(r: Option<R>) -> std::thread::JoinHandle<Vec<u8>> {
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                if let Some(mut r) = r {
                    let _ = r.read_to_end(&mut buf);
                }
                buf
            })
        }
        let (out, err) = (drain(self.take_stdout()), drain(self.take_stderr()));
        let status = self.wait_timeout(timeout);
        if status.is_none() {
            self.kill();
        }
        Output { status, stdout: out.join().unwrap_or_default(), stderr: err.join().unwrap_or_default() }
    }

    /// Wait for the exit (up to `timeout`, then kill) and return the exit code and stdout.
    pub fn finish(self, timeout: Duration) -> (Option<i32>, String) {
        let o = self.output(timeout);
        (o.status.and_then(|s| s.code()), o.stdout_text())
    }

    /// Send `sig` (e.g. SIGTERM for a clean shutdown), then [`Self::finish`].
    pub fn stop(self, sig: i32, timeout: Duration) -> (Option<i32>, String) {
        self.signal(sig);
        self.finish(timeout)
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if !self.reaped {
            self.kill();
        }
    }
}

/// What [`ChildGuard::output`] collected.
#[derive(Debug)]
pub struct Output {
    /// Exit status; `None` if the child outlived its timeout and was killed.
    pub status: Option<ExitStatus>,
    /// Everything written to a piped stdout.
    pub stdout: Vec<u8>,
    /// Everything written to a piped stderr.
    pub stderr: Vec<u8>,
}

impl Output {
    /// Exit code (`None` if killed by a signal or by the timeout).
    pub fn code(&self) -> Option<i32> {
        self.status.and_then(|s| s.code())
    }
    /// Whether the child exited with status 0.
    pub fn success(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }
    /// stdout as text.
    pub fn stdout_text(&self) -> String {
        String::from_utf8_lossy(&self.stdout).into_owned()
    }
    /// stderr as text.
    pub fn stderr_text(&self) -> String {
        String::from_utf8_lossy(&self.stderr).into_owned()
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signal_never_reaches_pid_0_or_a_reaped_child() {
        // A guard that has let go of its child: nothing to signal (the old guard sent kill(0, sig),
        // i.e. to the whole process group of the test).
        let empty = ChildGuard { child: None, reaped: false };
        assert_eq!(empty.signallable_pid(), None);
        assert!(!empty.signal(0));
        // A reaped child: its pid may belong to someone else by now.
        let mut g = ChildGuard::spawn("true", &[]);
        assert!(g.signallable_pid().is_some_and(|p| p > 0));
        assert!(g.wait_timeout(Duration::from_secs(10)).is_some_and(|s| s.success()));
        assert_eq!(g.signallable_pid(), None);
        assert!(!g.signal(libc::SIGTERM));
    }

    #[test]
    fn dropping_the_guard_kills_and_reaps_the_child() {
        let g = ChildGuard::spawn("sleep", &["30"]);
        let pid = g.pid().unwrap() as libc::pid_t;
        drop(g);
        // SAFETY: signal 0 only probes whether the pid exists.
        let alive = unsafe { libc::kill(pid, 0) } == 0;
        assert!(!alive, "child {pid} still exists after the guard was dropped");
    }

    #[test]
    fn output_reads_both_pipes_while_waiting_and_kills_on_timeout() {
        let mut cmd = Command::new("sh");
        // More than a pipe buffer (64 KB) on stdout: a guard that read only after the exit would
        // wait forever.
        cmd.args(["-c", "head -c 200000 /dev/zero; echo err >&2"]).stdout(Stdio::piped()).stderr(Stdio::piped());
        let o = ChildGuard::start(&mut cmd).output(Duration::from_secs(20));
        assert!(o.success(), "{o:?}");
        assert_eq!(o.stdout.len(), 200_000);
        assert_eq!(o.stderr_text(), "err\n");
        let o = ChildGuard::spawn("sleep", &["30"]).output(Duration::from_millis(200));
        assert!(o.status.is_none(), "killed after its timeout");
    }
}
