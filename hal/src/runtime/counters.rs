//! What the loop counts, and a whole-run lateness histogram.

use serde::Serialize;

/// Counters since start (printed as JSON when `hal run` exits).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Counters {
    /// Loop iterations.
    pub cycles: u64,
    /// Datagrams received from the robot (any length).
    pub datagrams: u64,
    /// Valid LowStates published.
    pub states_published: u64,
    /// Datagrams of the wrong length (dropped).
    pub bad_length: u64,
    /// Datagrams with a CRC mismatch (dropped).
    pub bad_crc: u64,
    /// Datagrams whose levelFlag is not 0xff (dropped).
    pub bad_level_flag: u64,
    /// Well-formed datagrams whose values fail `LowState::validate` (NaN, bad quaternion; dropped).
    pub invalid_state: u64,
    /// Valid datagrams whose tick is not on the current timeline (duplicate, reordered, or far
    /// ahead / reset and not yet confirmed; dropped).
    pub stale_state: u64,
    /// Times the tick unwrapper followed a new timeline (tick reset, or a gap longer than
    /// `MAX_FORWARD_US` confirmed by `RESYNC_AFTER` ticks).
    pub tick_resyncs: u64,
    /// Valid datagrams superseded by a newer one in the same cycle (not published).
    pub superseded_state: u64,
    /// socket `recv` errors other than "would block".
    pub recv_errors: u64,
    /// socket `send` errors.
    pub send_errors: u64,
    /// Datagrams sent.
    pub sent: u64,
    /// New LowCmds taken.
    pub commands: u64,
    /// LowCmds rejected by `validate()` (the subscriber's count).
    pub invalid_commands: u64,
    /// Cycles that sent the passive packet.
    pub passive_cycles: u64,
    /// Cycles that sent damping.
    pub damping_cycles: u64,
    /// Cycles that forwarded the stack's command.
    pub forward_cycles: u64,
    /// (motor, field) values clamped to the robot's limits.
    pub clamped_values: u64,
    /// (motor, field) values saturated to the wire's range.
    pub saturated_values: u64,
    /// Latched trips (e-stop, PowerProtect).
    pub trips: u64,
    /// Publish/receive failures on the bus.
    pub bus_errors: u64,
}

impl Counters {
    /// Datagrams rejected for their bytes (length, CRC, level flag, values).
    pub fn rejected_datagrams(&self) -> u64 {
        self.bad_length + self.bad_crc + self.bad_level_flag + self.invalid_state
    }
}

/// Histogram of wake-up lateness in 1 µs buckets up to 20 ms (one overflow bucket), allocated once.
#[derive(Debug, Clone)]
pub struct LatenessHistogram {
    buckets: Vec<u32>,
    count: u64,
    max_us: u64,
}

/// Percentiles of a [`LatenessHistogram`], µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatenessSummary {
    /// Samples.
    pub count: u64,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Maximum.
    pub max_us: f64,
}

impl Default for LatenessHistogram {
    fn default() -> Self {
        Self { buckets: vec![0; 20_001], count: 0, max_us: 0 }
    }
}

impl LatenessHistogram {
    /// Record one lateness, ns. Allocates nothing.
    pub fn record_ns(&mut self, ns: u64) {
        let us = ns / 1000;
        let i = (us as usize).min(self.buckets.len() - 1);
        self.buckets[i] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(us);
    }

    /// The summary (bucket lower bounds; the max is exact to 1 µs).
    pub fn summary(&self) -> LatenessSummary {
        let at = |p: f64| {
            let target = ((self.count as f64) * p).ceil().max(1.0) as u64;
            let mut seen = 0u64;
            for (i, &c) in self.buckets.iter().enumerate() {
                seen += c as u64;
                if seen >= target {
                    return i as f64;
                }
            }
            self.max_us as f64
        };
        if self.count == 0 {
            return LatenessSummary::default();
        }
        LatenessSummary { count: self.count, p50_us: at(0.5), p99_us: at(0.99), p999_us: at(0.999), max_us: self.max_us as f64 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_percentiles() {
        let mut h = LatenessHistogram::default();
        assert_eq!(h.summary(), LatenessSummary::default());
        for us in 0..1000u64 {
            h.record_ns(us * 1000 + 500);
        }
        h.record_ns(50_000_000);
        let s = h.summary();
        assert_eq!(s.count, 1001);
        assert_eq!(s.p50_us, 500.0);
        assert_eq!(s.p99_us, 990.0);
        assert_eq!(s.max_us, 50_000.0);
    }
}
