//! Wall-clock pacing of the real-time clock: robot time stays locked to the wall clock.
//!
//! Unlike a control loop's timer (which restarts its schedule after a late wake-up, so that a
//! controller never bursts), a simulated robot's clock must not slip: after a late wake-up the
//! ticks that fell due are run back to back (at most `max_burst` per wake-up). Only when the
//! simulation is further behind than that — it cannot keep up at all — does the schedule
//! restart, and the lost ticks are counted.

use msgs::monotonic_ns;

/// Absolute-deadline pacer with bounded catch-up.
#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: u64,
    start_ns: u64,
    next: u64,
    max_burst: u64,
    slipped: u64,
}

impl Pacer {
    /// Ticks every `period_ns` from now; at most `max_burst` ticks run per wake-up.
    pub fn new(period_ns: u64, max_burst: u64) -> Self {
        Self { period_ns, start_ns: monotonic_ns(), next: 1, max_burst: max_burst.max(1), slipped: 0 }
    }

    /// Restarts the schedule from now (e.g. when lock-step falls back to real time).
    pub fn restart(&mut self) {
        self.start_ns = monotonic_ns();
        self.next = 1;
    }

    /// Sleeps until the next tick is due; returns how many ticks are due now (≥ 1) and the
    /// lateness of the first, ns.
    pub fn wait(&mut self) -> (u64, u64) {
        let deadline = self.start_ns + self.next * self.period_ns;
        msgs::process::sleep_until_ns(deadline);
        let now = monotonic_ns();
        let late = now.saturating_sub(deadline);
        let due = 1 + late / self.period_ns;
        if due > self.max_burst {
            // Hopelessly behind: run one burst and restart the schedule from now.
            self.slipped += due - self.max_burst;
            self.start_ns = now;
            self.next = 1;
            return (self.max_burst, late);
        }
        self.next += due;
        (due, late)
    }

    /// Ticks given up since the start because the simulation could not keep up.
    pub fn slipped(&self) -> u64 {
        self.slipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_wake_up_is_caught_up_so_ticks_track_the_wall_clock() {
        let mut p = Pacer::new(1_000_000, 50);
        let t0 = monotonic_ns();
        let mut ticks = 0;
        while ticks < 30 {
            let (due, _) = p.wait();
            ticks += due;
            if ticks == 5 {
                std::thread::sleep(std::time::Duration::from_millis(10)); // a stall
            }
        }
        let elapsed_ms = (monotonic_ns() - t0) as f64 * 1e-6;
        // 30 ticks of 1 ms are due at 30 ms whatever the stall (only later, never earlier).
        assert!(elapsed_ms >= 29.9, "{elapsed_ms}");
        assert_eq!(p.slipped(), 0);
    }
}
