//! Wall-clock liveness: has a neighbour said anything recently?
//!
//! Control-data staleness is judged in robot time by each consumer; this watchdog answers a
//! different question — is the publishing process alive at all — and keeps working when a
//! lock-step simulator has stopped its clock.

use std::time::{Duration, Instant};

/// Fires when nothing was fed for longer than its timeout.
#[derive(Debug, Clone, Copy)]
pub struct Watchdog {
    timeout: Duration,
    last_fed: Option<Instant>,
    created: Instant,
}

impl Watchdog {
    /// A watchdog that expires `timeout` after the last [`Watchdog::feed`] (or after creation if
    /// never fed).
    pub fn new(timeout: Duration) -> Self {
        Self { timeout, last_fed: None, created: Instant::now() }
    }

    /// Record a sign of life.
    pub fn feed(&mut self) {
        self.last_fed = Some(Instant::now());
    }

    /// Whether it has ever been fed.
    pub fn ever_fed(&self) -> bool {
        self.last_fed.is_some()
    }

    /// Time since the last feed (or since creation).
    pub fn silence(&self) -> Duration {
        self.last_fed.unwrap_or(self.created).elapsed()
    }

    /// Whether the silence exceeds the timeout.
    pub fn expired(&self) -> bool {
        self.silence() > self.timeout
    }

    /// The timeout.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_expires_after_silence_and_recovers_on_feed() {
        let mut w = Watchdog::new(Duration::from_millis(20));
        assert!(!w.expired());
        std::thread::sleep(Duration::from_millis(30));
        assert!(w.expired() && !w.ever_fed());
        w.feed();
        assert!(!w.expired() && w.ever_fed());
    }
}
