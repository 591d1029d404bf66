//! Transient bus errors in a process loop: counted and logged (rate-limited), never a reason to
//! exit. The loop retries on its next iteration and degrades meanwhile (the estimator flags its
//! output stale, the tracker damps), so a neighbour sees the fault instead of a vanished process.

use std::time::Duration;

use tracing::warn;

use super::RateLimiter;
use crate::BusError;

/// Environment variable that injects bus errors, for process tests: `CALL=FIRST+COUNT[,…]` fails
/// calls FIRST..FIRST+COUNT (0-based) of the call named CALL (e.g. `receive OperatorCommand=300+500`).
/// Unset in normal runs: then no rule exists and `check` costs one empty-slice test.
pub const INJECT_ENV: &str = "HILQR_INJECT_BUS_FAULTS";

#[derive(Debug)]
struct Injection {
    what: String,
    first: u64,
    count: u64,
    calls: u64,
}

/// Counts a loop's bus errors and logs them at most once per second.
#[derive(Debug)]
pub struct BusFaults {
    total: u64,
    consecutive: u64,
    log: RateLimiter,
    inject: Vec<Injection>,
}

impl Default for BusFaults {
    fn default() -> Self {
        Self::new()
    }
}

impl BusFaults {
    /// No errors yet.
    pub fn new() -> Self {
        let inject = std::env::var(INJECT_ENV).map(|v| parse_injections(&v)).unwrap_or_default();
        if !inject.is_empty() {
            warn!(?inject, "{INJECT_ENV}: injecting bus errors (tests only)");
        }
        Self { total: 0, consecutive: 0, log: RateLimiter::new(Duration::from_secs(1)), inject }
    }

    fn injected(&mut self, what: &str) -> bool {
        let mut fail = false;
        for i in self.inject.iter_mut().filter(|i| i.what == what) {
            fail |= (i.first..i.first.saturating_add(i.count)).contains(&i.calls);
            i.calls += 1;
        }
        fail
    }

    /// The value of a bus call, or `None` after counting and (rate-limited) logging its error.
    /// `what` names the call, e.g. "receive LowState"; `then` says what the loop does instead.
    pub fn check<T>(&mut self, what: &str, then: &str, r: Result<T, BusError>) -> Option<T> {
        let r = if !self.inject.is_empty() && self.injected(what) { Err(BusError::Io { op: "injected", service: "test", reason: INJECT_ENV.into() }) } else { r };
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

fn parse_injections(v: &str) -> Vec<Injection> {
    v.split(',')
        .filter_map(|rule| {
            let (what, range) = rule.rsplit_once('=')?;
            let (first, count) = range.split_once('+')?;
            Some(Injection { what: what.trim().to_string(), first: first.trim().parse().ok()?, count: count.trim().parse().ok()?, calls: 0 })
        })
        .collect()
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

    #[test]
    fn injection_rules_fail_exactly_the_given_calls() {
        let mut f = BusFaults::new();
        f.inject = parse_injections("receive X=2+3, publish Y=0+1");
        let got: Vec<bool> = (0..7).map(|_| f.check("receive X", "-", Ok(())).is_some()).collect();
        assert_eq!(got, [true, true, false, false, false, true, true]);
        assert_eq!(f.check("publish Y", "-", Ok(())), None);
        assert_eq!(f.check("publish Y", "-", Ok(())), Some(()));
        assert_eq!(f.total(), 4);
    }
}
