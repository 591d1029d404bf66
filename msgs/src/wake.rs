//! Sleeping on several topics at once.
//!
//! A [`TopicSubscriber::wait`] sleeps on one topic's event. A process that must act on whichever
//! of two topics changes first — the tracker answers a new estimate *and* re-answers the last one
//! when a new plan arrives (the lock-step gate waits for that answer) — would otherwise sleep on
//! one and notice the other only at its timeout: 10 ms per gated tick, which made a lock-step
//! baseline run ten times slower than its computation.
//!
//! [`wait_any`] is one `ppoll(2)` over the subscribers' listener descriptors (what iceoryx2's
//! `WaitSet` does on Linux, without its per-wake allocation and without guards that borrow the
//! subscribers for the life of the loop), then drains the pending notifications of every
//! listener that fired, so that a level-triggered descriptor does not wake the next call at once.

use std::time::Duration;

use iceoryx2::prelude::FileDescriptorBased;

use crate::service::{BusError, TopicSubscriber, WaitOutcome};
use crate::topics::Topic;

/// The most subscribers one [`wait_any`] watches (the descriptors live on the stack).
pub const MAX_WAKE_SOURCES: usize = 8;

/// A subscriber whose publishers' notifications can end a [`wait_any`].
pub trait WakeSource {
    /// The listener's descriptor (readable while a notification is pending).
    fn wake_fd(&self) -> i32;
    /// Consume the pending notifications without blocking.
    fn drain_notifications(&self) -> Result<(), BusError>;
}

impl<T: Topic> WakeSource for TopicSubscriber<T> {
    fn wake_fd(&self) -> i32 {
        // SAFETY: the descriptor is only read (polled) while `self` — its owner — is borrowed.
        unsafe { self.listener().file_descriptor().native_handle() }
    }

    fn drain_notifications(&self) -> Result<(), BusError> {
        self.listener().try_wait(|_| {}).map(|_| ()).map_err(|e| BusError::Io { op: "drain notifications", service: T::SERVICE, reason: format!("{e:?}") })
    }
}

/// Sleep until a publisher of any of `sources` notifies or `timeout` passes. Consumes the pending
/// notifications of the sources that fired; allocates nothing.
pub fn wait_any(sources: &[&dyn WakeSource], timeout: Duration) -> Result<WaitOutcome, BusError> {
    if sources.is_empty() || sources.len() > MAX_WAKE_SOURCES {
        return Err(BusError::Io { op: "wait_any", service: "-", reason: format!("{} sources (1..={MAX_WAKE_SOURCES} allowed)", sources.len()) });
    }
    let mut fds = [libc::pollfd { fd: -1, events: 0, revents: 0 }; MAX_WAKE_SOURCES];
    for (p, s) in fds.iter_mut().zip(sources) {
        *p = libc::pollfd { fd: s.wake_fd(), events: libc::POLLIN, revents: 0 };
    }
    let ts = libc::timespec { tv_sec: timeout.as_secs().min(i64::MAX as u64) as libc::time_t, tv_nsec: timeout.subsec_nanos() as libc::c_long };
    // SAFETY: `fds` holds `sources.len()` initialised entries; no signal mask is changed.
    let rc = unsafe { libc::ppoll(fds.as_mut_ptr(), sources.len() as libc::nfds_t, &ts, std::ptr::null()) };
    if rc < 0 {
        let err = std::io::Error::last_os_error();
        if err.kind() == std::io::ErrorKind::Interrupted {
            return Ok(WaitOutcome::Interrupted);
        }
        return Err(BusError::Io { op: "wait_any", service: "-", reason: err.to_string() });
    }
    if rc == 0 {
        return Ok(WaitOutcome::TimedOut);
    }
    for (p, s) in fds.iter().zip(sources) {
        if p.revents != 0 {
            s.drain_notifications()?;
        }
    }
    Ok(WaitOutcome::Notified)
}
