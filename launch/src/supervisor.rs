//! Starting, watching, restarting and stopping the stack's processes.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::stack::{ProcessSpec, RestartPolicy, StackSpec};

/// A child prints a line starting with this marker followed by one JSON object to contribute to
/// the launcher's summary (e.g. the tracker's fall/deviation figures).
pub const SUMMARY_MARKER: &str = "HILQR_SUMMARY ";

/// How the stack ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// A `ScenarioEvent::End` arrived.
    ScenarioEnd,
    /// The scenario's timeout passed first.
    Timeout,
    /// Ctrl-C / SIGTERM.
    Interrupted,
    /// A process failed and could not (or may not) be restarted.
    ProcessFailed,
    /// Every process exited on its own with success.
    AllExited,
}

impl Outcome {
    /// Name used in the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::ScenarioEnd => "scenario_end",
            Outcome::Timeout => "timeout",
            Outcome::Interrupted => "interrupted",
            Outcome::ProcessFailed => "process_failed",
            Outcome::AllExited => "all_exited",
        }
    }
}

/// A log line or summary from a child.
pub enum ChildLine {
    /// Ordinary output line (stdout or stderr).
    Log { name: String, stderr: bool, line: String },
    /// A summary contribution.
    Summary { name: String, json: serde_json::Value },
}

struct Running {
    spec: ProcessSpec,
    path: PathBuf,
    child: Option<Child>,
    readers: Vec<JoinHandle<()>>,
    restarts: u32,
    last_status: Option<ExitStatus>,
    started: bool,
    failed: bool,
}

/// Per-process result for the summary.
#[derive(Debug, Clone)]
pub struct ProcessReport {
    /// Tag.
    pub name: String,
    /// Restarts performed.
    pub restarts: u32,
    /// Exit code of the last run (None: killed by a signal or still running when stopped).
    pub exit_code: Option<i32>,
    /// Whether it failed beyond its restart policy.
    pub failed: bool,
}

/// The running stack.
pub struct Supervisor {
    procs: Vec<Running>,
    prefix: String,
    out_dir: String,
    lines_tx: mpsc::Sender<ChildLine>,
    /// Receives children's output lines.
    pub lines: mpsc::Receiver<ChildLine>,
    start: Instant,
    /// Entries not running now that can be swapped in (`alternative_to`, and swapped-out ones).
    alternatives: Vec<(ProcessSpec, PathBuf)>,
}

impl Supervisor {
    /// Prepare the stack (binaries already located).
    pub fn new(stack: &StackSpec, paths: Vec<PathBuf>, prefix: &str, out_dir: &str) -> Self {
        let (lines_tx, lines) = mpsc::channel();
        let procs = stack
            .processes
            .iter()
            .cloned()
            .zip(paths)
            .map(|(spec, path)| Running { spec, path, child: None, readers: Vec::new(), restarts: 0, last_status: None, started: false, failed: false })
            .collect();
        Self { procs, prefix: prefix.to_string(), out_dir: out_dir.to_string(), lines_tx, lines, start: Instant::now(), alternatives: Vec::new() }
    }

    /// Entries that `swap` may start in place of a running process (binary paths located).
    pub fn with_alternatives(mut self, alternatives: Vec<(ProcessSpec, PathBuf)>) -> Self {
        self.alternatives = alternatives;
        self
    }

    /// Stop one running process: SIGTERM, SIGKILL after `grace`; its output readers are joined.
    fn stop_slot(&mut self, slot: usize, grace: Duration) {
        let p = &mut self.procs[slot];
        if let Some(mut c) = p.child.take() {
            // SAFETY: kill(2) on our own child's pid, not yet reaped (we hold its Child).
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
            p.last_status = wait_or_kill(&mut c, &p.spec.name, Instant::now() + grace, grace, Duration::from_millis(1));
        }
        for r in p.readers.drain(..) {
            let _ = r.join();
        }
    }

    /// Replace the running process `from` by the entry `to` (an alternative of the same process).
    /// With `to.swap_overlap_ms == 0`, **stop-before-start**: `from` gets SIGTERM and is reaped,
    /// then `to` starts (never two publishers: required for `LowState`, which allows one). Above
    /// 0, **make-before-break**: `to` starts first and `from` is stopped `swap_overlap_ms` later,
    /// so `to`'s start-up (node, ports, its first computation) is hidden; the consumers take the
    /// latest sample of either publisher meanwhile. Returns what happened, with the times.
    pub fn swap(&mut self, from: &str, to: &str) -> Result<serde_json::Value, String> {
        let slot = self.procs.iter().position(|p| p.spec.name == from && p.child.is_some()).ok_or_else(|| format!("`{from}` is not running"))?;
        let group = |s: &ProcessSpec| s.alternative_to.clone().unwrap_or_else(|| s.name.clone());
        let ai = self.alternatives.iter().position(|(s, _)| s.name == to).ok_or_else(|| format!("`{to}` is not a stopped entry of the stack"))?;
        if group(&self.alternatives[ai].0) != group(&self.procs[slot].spec) {
            return Err(format!("`{to}` is not an alternative of `{from}`"));
        }
        let (spec, path) = self.alternatives.remove(ai);
        let overlap = spec.swap_overlap_ms;
        let incoming = Running { spec, path, child: None, readers: Vec::new(), restarts: 0, last_status: None, started: false, failed: false };
        let r = self.replace(slot, incoming, overlap)?;
        let old = self.procs.len() - 1;
        let old = self.procs.remove(old);
        self.alternatives.push((old.spec, old.path));
        eprintln!("[launch] swapped {from} -> {to} ({r})");
        let mut r = r;
        r["command"] = "swap".into();
        r["from"] = from.into();
        r["to"] = to.into();
        Ok(r)
    }

    /// Put `incoming` into `slot`; the process it replaces ends up stopped, last in `procs`.
    fn replace(&mut self, slot: usize, mut incoming: Running, overlap_ms: f64) -> Result<serde_json::Value, String> {
        let t0 = Instant::now();
        let mode;
        if overlap_ms > 0.0 {
            mode = "make-before-break";
            Self::spawn(&self.prefix, &self.out_dir, &self.lines_tx, &mut incoming)?;
            std::thread::sleep(Duration::from_secs_f64(overlap_ms * 1e-3));
            let outgoing = std::mem::replace(&mut self.procs[slot], incoming);
            self.procs.push(outgoing);
            let last = self.procs.len() - 1;
            self.stop_slot(last, Duration::from_secs(3));
        } else {
            mode = "stop-before-start";
            self.stop_slot(slot, Duration::from_secs(3));
            Self::spawn(&self.prefix, &self.out_dir, &self.lines_tx, &mut incoming)?;
            let outgoing = std::mem::replace(&mut self.procs[slot], incoming);
            self.procs.push(outgoing);
        }
        Ok(serde_json::json!({"ok": true, "mode": mode, "overlap_ms": overlap_ms, "took_ms": t0.elapsed().as_secs_f64() * 1e3}))
    }

    /// Stop and start the running process `name` again (as [`Self::swap`], with its own
    /// `swap_overlap_ms`).
    pub fn restart(&mut self, name: &str) -> Result<serde_json::Value, String> {
        let slot = self.procs.iter().position(|p| p.spec.name == name && p.child.is_some()).ok_or_else(|| format!("`{name}` is not running"))?;
        let p = &self.procs[slot];
        let incoming = Running { spec: p.spec.clone(), path: p.path.clone(), child: None, readers: Vec::new(), restarts: p.restarts, last_status: None, started: false, failed: false };
        let overlap = p.spec.swap_overlap_ms;
        let mut r = self.replace(slot, incoming, overlap)?;
        self.procs.pop();
        eprintln!("[launch] restarted {name} ({r})");
        r["command"] = "restart".into();
        r["name"] = name.into();
        Ok(r)
    }

    /// (name, pid) of every running process.
    pub fn pids(&self) -> Vec<(String, u32)> {
        self.procs.iter().filter_map(|p| p.child.as_ref().map(|c| (p.spec.name.clone(), c.id()))).collect()
    }

    /// Run one control command: `swap FROM TO` or `restart NAME`.
    pub fn command(&mut self, line: &str) -> serde_json::Value {
        let words: Vec<&str> = line.split_whitespace().collect();
        let r = match words.as_slice() {
            ["swap", from, to] => self.swap(from, to),
            ["restart", name] => self.restart(name),
            _ => Err(format!("unknown command `{line}` (swap FROM TO | restart NAME)")),
        };
        r.unwrap_or_else(|e| {
            eprintln!("[launch] control: {e}");
            serde_json::json!({"ok": false, "error": e})
        })
    }

    fn spawn(prefix: &str, out_dir: &str, tx: &mpsc::Sender<ChildLine>, p: &mut Running) -> Result<(), String> {
        let mut cmd = Command::new(&p.path);
        cmd.args(crate::stack::expand_args(&p.spec.args, out_dir, prefix));
        if p.spec.pass_prefix {
            cmd.arg("--prefix").arg(prefix);
        }
        cmd.env("HILQR_PREFIX", prefix).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
        if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
            cmd.env("IOX2_LOG_LEVEL", "Error");
        }
        let mut child = cmd.spawn().map_err(|e| format!("cannot start {}: {e}", p.path.display()))?;
        let out = child.stdout.take().expect("piped stdout");
        let err = child.stderr.take().expect("piped stderr");
        p.readers.push(reader(p.spec.name.clone(), false, BufReader::new(out), tx.clone()));
        p.readers.push(reader(p.spec.name.clone(), true, BufReader::new(err), tx.clone()));
        p.child = Some(child);
        p.started = true;
        Ok(())
    }

    /// Start processes whose start delay has passed; watch for exits and apply restart policies.
    /// Returns `Some(outcome)` when the stack cannot go on (a failed process, or all done).
    pub fn poll(&mut self) -> Option<Outcome> {
        let elapsed = self.start.elapsed().as_secs_f64();
        let mut failed = false;
        for p in &mut self.procs {
            if !p.started && elapsed >= p.spec.start_delay_s {
                if let Err(e) = Self::spawn(&self.prefix, &self.out_dir, &self.lines_tx, p) {
                    eprintln!("[launch] {e}");
                    p.failed = true;
                    p.started = true;
                    failed = true;
                }
                continue;
            }
            let Some(child) = p.child.as_mut() else { continue };
            let Ok(Some(status)) = child.try_wait() else { continue };
            p.child = None;
            p.last_status = Some(status);
            let wants_restart = match p.spec.restart {
                RestartPolicy::Never => false,
                RestartPolicy::OnFailure => !status.success(),
                RestartPolicy::Always => true,
            };
            if wants_restart && p.restarts < p.spec.max_restarts {
                p.restarts += 1;
                eprintln!("[launch] {} exited ({status}); restart {}/{}", p.spec.name, p.restarts, p.spec.max_restarts);
                if let Err(e) = Self::spawn(&self.prefix, &self.out_dir, &self.lines_tx, p) {
                    eprintln!("[launch] {e}");
                    p.failed = true;
                    failed = true;
                }
            } else if !status.success() {
                eprintln!("[launch] {} failed ({status})", p.spec.name);
                p.failed = true;
                failed = true;
            }
        }
        if failed {
            return Some(Outcome::ProcessFailed);
        }
        let all_done = self.procs.iter().all(|p| p.started && p.child.is_none());
        all_done.then_some(Outcome::AllExited)
    }

    /// SIGTERM every running child, wait up to `grace`, SIGKILL the rest, and join the log readers
    /// (so every child line has been forwarded before the summary is printed).
    pub fn stop(&mut self, grace: Duration) {
        for p in &self.procs {
            if let Some(c) = &p.child {
                // SAFETY: kill(2) on a child we spawned and have not reaped.
                unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
            }
        }
        let deadline = Instant::now() + grace;
        for p in &mut self.procs {
            if let Some(mut c) = p.child.take() {
                p.last_status = wait_or_kill(&mut c, &p.spec.name, deadline, grace, Duration::from_millis(10));
            }
            for r in p.readers.drain(..) {
                let _ = r.join();
            }
        }
    }

    /// Per-process results.
    pub fn reports(&self) -> Vec<ProcessReport> {
        self.procs
            .iter()
            .map(|p| ProcessReport { name: p.spec.name.clone(), restarts: p.restarts, exit_code: p.last_status.and_then(|s| s.code()), failed: p.failed })
            .collect()
    }
}

/// Waits for a signalled child until `deadline`, polling every `poll`, then SIGKILLs it. `None`
/// only if even the wait after the kill failed (the child is then already reaped or gone).
fn wait_or_kill(c: &mut Child, name: &str, deadline: Instant, grace: Duration, poll: Duration) -> Option<ExitStatus> {
    loop {
        if let Ok(Some(s)) = c.try_wait() {
            return Some(s);
        }
        if Instant::now() > deadline {
            eprintln!("[launch] {name} did not stop within {grace:?}; killing it");
            let _ = c.kill();
            return c.wait().ok();
        }
        std::thread::sleep(poll);
    }
}

fn reader<R: std::io::Read + Send + 'static>(name: String, stderr: bool, r: BufReader<R>, tx: mpsc::Sender<ChildLine>) -> JoinHandle<()> {
    std::thread::spawn(move || {
        for line in r.lines() {
            let Ok(line) = line else { break };
            let msg = match line.strip_prefix(SUMMARY_MARKER).and_then(|j| serde_json::from_str(j).ok()) {
                Some(json) => ChildLine::Summary { name: name.clone(), json },
                None => ChildLine::Log { name: name.clone(), stderr, line },
            };
            if tx.send(msg).is_err() {
                break;
            }
        }
    })
}

/// Collects summaries and forwards log lines with their process tag.
#[derive(Default)]
pub struct LineSink {
    /// Summary contributions by process name (the latest per process).
    pub summaries: BTreeMap<String, serde_json::Value>,
}

impl LineSink {
    /// Forward or collect one line.
    pub fn handle(&mut self, l: ChildLine) {
        match l {
            ChildLine::Log { name, stderr: false, line } => println!("[{name}] {line}"),
            ChildLine::Log { name, stderr: true, line } => eprintln!("[{name}] {line}"),
            ChildLine::Summary { name, json } => {
                println!("[{name}] summary: {json}");
                self.summaries.insert(name, json);
            }
        }
    }
}
