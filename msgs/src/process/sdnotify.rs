//! systemd's notify protocol for `Type=notify` units with `WatchdogSec=`, kept off the control loop.
//!
//! ```rust,ignore
//! let bus = msgs::Bus::new(&prefix, "tracker")?;
//! /* … open every port (and bind sockets) … */
//! let sd = msgs::process::SystemdNotify::ready("tracking");   // READY=1, starts the helper
//! let beat = sd.heartbeat();
//! while !shutdown_requested() {
//!     /* one iteration that completed its work */
//!     beat.beat();                                             // one relaxed atomic add
//! }
//! sd.stopping();                                               // STOPPING=1
//! ```
//!
//! The loop never makes a syscall for systemd: it bumps an atomic counter ([`Heartbeat::beat`]) once
//! per iteration that completed its work (woken by data or by its own wait timeout). A helper thread
//! (normal priority, created before the loop starts) wakes every quarter of `WATCHDOG_USEC` and
//! sends `WATCHDOG=1` only if the counter moved since its last wake-up, so a loop that blocks,
//! deadlocks or spins in one iteration stops the keep-alives and systemd's watchdog (granularity
//! ~250 ms, a liveness backstop, not the millisecond safety watchdogs) kills and restarts it. A
//! missing neighbour is *not* a reason to stop beating: each process already survives that with
//! its data-age watchdogs (damping), and a restart would not bring the neighbour back.
//!
//! Without `NOTIFY_SOCKET` (run by `launch`, a test, a shell) everything here is a no-op and no
//! thread is started.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use sd_notify::NotifyState;

/// Count of healthy loop iterations; cloned into the control loop, read by the helper thread.
#[derive(Debug, Clone, Default)]
pub struct Heartbeat(Arc<AtomicU64>);

impl Heartbeat {
    /// One healthy iteration: a relaxed atomic add, no syscall, never blocks.
    #[inline]
    pub fn beat(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }

    /// Iterations counted so far.
    pub fn count(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// The process's side of systemd's notify protocol: READY, watchdog keep-alives, STOPPING.
#[derive(Debug)]
pub struct SystemdNotify {
    heartbeat: Heartbeat,
    stop: Arc<AtomicBool>,
    helper: Option<JoinHandle<()>>,
    enabled: bool,
}

impl SystemdNotify {
    /// Call once every port is open (and every socket bound): sends `READY=1` with `STATUS=status`
    /// and, if the manager set `WATCHDOG_USEC`, starts the keep-alive helper thread. A no-op
    /// (apart from returning a heartbeat nobody reads) without `NOTIFY_SOCKET`.
    pub fn ready(status: &str) -> Self {
        let heartbeat = Heartbeat::default();
        let stop = Arc::new(AtomicBool::new(false));
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        if !enabled {
            return Self { heartbeat, stop, helper: None, enabled };
        }
        if let Err(e) = sd_notify::notify(&[NotifyState::Ready, NotifyState::Status(status)]) {
            tracing::warn!(error = %e, "sd_notify READY failed");
        }
        let helper = sd_notify::watchdog_enabled().map(|interval| {
            let (hb, stop) = (heartbeat.clone(), stop.clone());
            std::thread::Builder::new()
                .name("sd-watchdog".into())
                .spawn(move || keep_alive(hb, stop, interval))
                .expect("spawn the sd-notify watchdog thread")
        });
        Self { heartbeat, stop, helper, enabled }
    }

    /// The counter the control loop bumps after each healthy iteration.
    pub fn heartbeat(&self) -> Heartbeat {
        self.heartbeat.clone()
    }

    /// Whether a service manager is listening (`NOTIFY_SOCKET` was set).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Say the process is stopping (`STOPPING=1`) and end the keep-alives. Call outside the loop.
    pub fn stopping(&self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = &self.helper {
            h.thread().unpark();
        }
        if self.enabled {
            let _ = sd_notify::notify(&[NotifyState::Stopping]);
        }
    }
}

impl Drop for SystemdNotify {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.helper.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

/// Period of the helper's checks: a quarter of the watchdog interval (systemd asks for a
/// keep-alive at least every half interval), at least 1 ms.
pub fn keep_alive_period(watchdog: Duration) -> Duration {
    (watchdog / 4).max(Duration::from_millis(1))
}

fn keep_alive(hb: Heartbeat, stop: Arc<AtomicBool>, interval: Duration) {
    // A unit with CPUSchedulingPolicy=fifo starts every thread at FIFO: this one makes syscalls
    // that may block (a socket per message), so it drops to SCHED_OTHER (always permitted).
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param for SCHED_OTHER.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
    let period = keep_alive_period(interval);
    let mut last = hb.count();
    let mut healthy = true;
    let mut next = std::time::Instant::now() + period;
    while !stop.load(Ordering::SeqCst) {
        // park_timeout may return early (unpark or spuriously): sleep to the absolute deadline.
        let now = std::time::Instant::now();
        if now < next {
            std::thread::park_timeout(next - now);
            continue;
        }
        next += period;
        if next < now {
            next = now + period;
        }
        let c = hb.count();
        if c != last {
            let r = if healthy {
                sd_notify::notify(&[NotifyState::Watchdog])
            } else {
                sd_notify::notify(&[NotifyState::Watchdog, NotifyState::Status("running")])
            };
            if let Err(e) = r {
                tracing::warn!(error = %e, "sd_notify WATCHDOG failed");
            }
            healthy = true;
        } else if healthy {
            healthy = false;
            let status = format!("control loop stalled: no healthy iteration for {} ms", period.as_millis());
            let _ = sd_notify::notify(&[NotifyState::Status(&status)]);
            tracing::warn!(period_ms = period.as_millis() as u64, "control loop made no healthy iteration: withholding the systemd keep-alive");
        }
        last = c;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heartbeat_counts_and_the_period_is_a_quarter_of_the_watchdog() {
        let h = Heartbeat::default();
        let h2 = h.clone();
        h.beat();
        h2.beat();
        assert_eq!(h.count(), 2);
        assert_eq!(keep_alive_period(Duration::from_secs(1)), Duration::from_millis(250));
        assert_eq!(keep_alive_period(Duration::from_micros(100)), Duration::from_millis(1));
    }
}
