//! Logs that never block a realtime loop, and rate-limited warnings.

use std::time::{Duration, Instant};

use tracing_subscriber::EnvFilter;

/// Flushes the non-blocking log writer when dropped.
pub type LogGuard = tracing_appender::non_blocking::WorkerGuard;

/// Install a tracing subscriber writing to stderr through a non-blocking writer (a background
/// thread does the I/O; if it falls behind, lines are dropped rather than stalling the loop).
pub fn init_logging(process: &str, filter: &str) -> LogGuard {
    let (writer, guard) = tracing_appender::non_blocking::NonBlockingBuilder::default()
        .lossy(true)
        .thread_name(&format!("{process}-log"))
        .finish(std::io::stderr());
    let filter = EnvFilter::try_new(filter).unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt().with_env_filter(filter).with_writer(writer).with_target(true).with_ansi(false).try_init();
    guard
}

/// Lets one message through per interval and counts the ones it held back, so a bad packet at
/// 1 kHz produces one log line a second ("... (999 more suppressed)") instead of a flood.
#[derive(Debug)]
pub struct RateLimiter {
    interval: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimiter {
    /// At most one message per `interval`.
    pub fn new(interval: Duration) -> Self {
        Self { interval, last: None, suppressed: 0 }
    }

    /// `Some(n)` if a message may be logged now (n: how many were suppressed since the last one),
    /// `None` if this one should be suppressed.
    pub fn check(&mut self) -> Option<u64> {
        self.check_at(Instant::now())
    }

    /// [`Self::check`] at a given instant (for tests).
    pub fn check_at(&mut self, now: Instant) -> Option<u64> {
        match self.last {
            Some(t) if now.duration_since(t) < self.interval => {
                self.suppressed += 1;
                None
            }
            _ => {
                self.last = Some(now);
                Some(std::mem::take(&mut self.suppressed))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_limiter_passes_one_per_interval_and_counts_the_rest() {
        let mut r = RateLimiter::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(r.check_at(t0), Some(0));
        for i in 1..1000 {
            assert_eq!(r.check_at(t0 + Duration::from_millis(i)), None);
        }
        assert_eq!(r.check_at(t0 + Duration::from_millis(1001)), Some(999));
    }
}
