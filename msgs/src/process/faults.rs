//! Transient bus errors in a process loop: counted and logged (rate-limited), never a reason to
//! exit. The loop retries on its next iteration and degrades meanwhile (the estimator flags its
//! output stale, the tracker damps), so a neighbour sees the fault instead of a vanished process.

use std::time::Duration;

use tracing::warn;

use super::RateLimiter;
use crate::BusError;

/// Counts a loop's bus errors and logs them at most once per second.
#[derive(Debug)]
pub struct BusFaults {
    total: u64,
    consecutive: u64,
    log: RateLimiter,
}

impl Default for BusFaults {
    fn default() -> Self {
        Self::new()
    }
}

impl BusFaults {
    /// No errors yet.
    pub fn new() -> Self {
        Self { total: 0, consecutive: 0, log: RateLimiter::new(Duration::from_secs(1)) }
    }

    /// The value of a bus call, or `None` after counting and (rate-limited) logging its error.
    /// `what` names the call, e.g. "receive LowState"; `then` says what the loop does instead.
    pub fn check<T>(&mut self, what: &str, then: &str, r: Result<T, BusError>) -> Option<T> {
        match r {
            Ok(v) => {
                self.consecutive = 0;
                Some(v)
            }
            Err(e) => {
                self.total += 1;
                self.consecutive += 1;
                if let Some(suppressed) = self.log.check() {
                    warn!(error = %e, total = self.total, suppressed, "{what} failed: {then}");
                }
                None
            }
        }
    }

    /// Bus errors since start.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Errors since the last successful call.
    pub fn consecutive(&self) -> u64 {
        self.consecutive
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_counted_and_turned_into_none() {
        let mut f = BusFaults::new();
        let err = || Err::<u32, _>(BusError::Io { op: "receive", service: "hilqr/low_state", reason: "test".into() });
        assert_eq!(f.check("receive", "retrying", err()), None);
        assert_eq!(f.check("receive", "retrying", err()), None);
        assert_eq!((f.total(), f.consecutive()), (2, 2));
        assert_eq!(f.check("receive", "retrying", Ok(7)), Some(7));
        assert_eq!((f.total(), f.consecutive()), (2, 0));
    }
}
