//! Unwrapping the A1's 32-bit µs tick (wraps every 71.6 minutes) into a 64-bit robot time.

/// Largest forward step between two accepted ticks taken at face value, µs. The robot sends a
/// state per command (500 Hz-1 kHz) and the hal keeps the newest per cycle, so normal steps are a
/// few ms; a longer one needs [`RESYNC_AFTER`] consistent ticks before it is believed (one
/// valid-CRC datagram with a tick far ahead must not move robot time, and make every later state
/// look like a stale one).
pub const MAX_FORWARD_US: u64 = 100_000;

/// Consecutive consistent ticks (each 1 µs..[`MAX_FORWARD_US`] after the previous) off the current
/// timeline after which the unwrapper resynchronises to them: after an MCU tick reset, or after
/// a gap longer than `MAX_FORWARD_US`.
pub const RESYNC_AFTER: u32 = 5;

/// How a tick relates to the previous one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickStep {
    /// The first tick seen.
    First,
    /// Later than the previous tick by this many µs (wrap-around included), at most
    /// [`MAX_FORWARD_US`].
    Forward(u64),
    /// Equal to the previous tick (a duplicate state).
    Same,
    /// Earlier than the previous tick by this many µs: a reordered or replayed datagram, or the
    /// start of a new timeline (tick reset) not yet confirmed.
    Backward(u64),
    /// Later than the previous tick by more than [`MAX_FORWARD_US`] (this many µs), not yet
    /// confirmed by [`RESYNC_AFTER`] consistent ticks.
    Jump(u64),
    /// This tick completes [`RESYNC_AFTER`] consistent ticks off the old timeline: the
    /// unwrapper follows the new one. Robot time stays increasing: it moves on by the confirmed
    /// ticks' span (after a tick reset) or by the real forward jump (after a long gap).
    Resync,
}

impl TickStep {
    /// Whether a tick with this step is published (moves robot time forward).
    pub fn accepted(self) -> bool {
        matches!(self, TickStep::First | TickStep::Forward(_) | TickStep::Resync)
    }
}

/// Ticks off the current timeline that agree with each other.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    first_raw: u32,
    last_raw: u32,
    count: u32,
}

/// Extends the wrapping u32 tick to u64 µs. The step between two ticks is taken as the signed
/// 32-bit difference, so a forward step of up to 2³¹ µs (35 minutes) across the wrap is read
/// correctly, and a small backward step (a stale datagram) is recognised instead of being taken
/// for a 71-minute jump. It never gets stuck: ticks that consistently disagree with the current
/// timeline (a reset MCU, a long gap) take over after [`RESYNC_AFTER`] of them.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickUnwrapper {
    last_raw: Option<u32>,
    time_us: u64,
    candidate: Option<Candidate>,
    resyncs: u64,
}

fn step_of(from: u32, to: u32) -> i64 {
    to.wrapping_sub(from) as i32 as i64
}

fn consistent(from: u32, to: u32) -> bool {
    let d = step_of(from, to);
    d > 0 && d as u64 <= MAX_FORWARD_US
}

impl TickUnwrapper {
    /// A new unwrapper; the first tick maps to itself.
    pub fn new() -> Self {
        Self::default()
    }

    /// The candidate run `tick` would make (None if it does not continue the current one).
    fn extended(&self, tick: u32) -> Candidate {
        match self.candidate {
            Some(c) if consistent(c.last_raw, tick) => Candidate { last_raw: tick, count: c.count + 1, ..c },
            _ => Candidate { first_raw: tick, last_raw: tick, count: 1 },
        }
    }

    /// Look at `tick` without accepting it: what step would it be, and at which unwrapped time.
    pub fn peek(&self, tick: u32) -> (u64, TickStep) {
        let Some(last) = self.last_raw else { return (tick as u64, TickStep::First) };
        let d = step_of(last, tick);
        if d == 0 {
            return (self.time_us, TickStep::Same);
        }
        if d > 0 && d as u64 <= MAX_FORWARD_US {
            return (self.time_us + d as u64, TickStep::Forward(d as u64));
        }
        let c = self.extended(tick);
        if c.count >= RESYNC_AFTER {
            // Forward of the old timeline: the gap was real, keep it. Otherwise (a reset): go on
            // from the old time by what the confirmed ticks span.
            let advance = if d > 0 { d as u64 } else { step_of(c.first_raw, c.last_raw).max(1) as u64 };
            return (self.time_us.saturating_add(advance), TickStep::Resync);
        }
        if d > 0 {
            (self.time_us.saturating_add(d as u64), TickStep::Jump(d as u64))
        } else {
            let back = d.unsigned_abs();
            (self.time_us.saturating_sub(back), TickStep::Backward(back))
        }
    }

    /// Take `tick` into account; returns the unwrapped µs and the step (as [`Self::peek`]).
    /// Accepted ticks ([`TickStep::accepted`]) move the time; backward and far-ahead ones are not
    /// accepted but remembered as a possible new timeline; duplicates change nothing.
    pub fn update(&mut self, tick: u32) -> (u64, TickStep) {
        let (t, step) = self.peek(tick);
        match step {
            TickStep::First | TickStep::Forward(_) | TickStep::Resync => {
                if step == TickStep::Resync {
                    self.resyncs += 1;
                }
                self.last_raw = Some(tick);
                self.time_us = t;
                self.candidate = None;
            }
            TickStep::Backward(_) | TickStep::Jump(_) => self.candidate = Some(self.extended(tick)),
            TickStep::Same => {}
        }
        (t, step)
    }

    /// The current unwrapped time, µs.
    pub fn time_us(&self) -> u64 {
        self.time_us
    }

    /// Resynchronisations since start.
    pub fn resyncs(&self) -> u64 {
        self.resyncs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwraps_across_the_32_bit_boundary() {
        let mut u = TickUnwrapper::new();
        assert_eq!(u.update(u32::MAX - 1500), ((u32::MAX - 1500) as u64, TickStep::First));
        assert_eq!(u.update(u32::MAX - 500), ((u32::MAX - 500) as u64, TickStep::Forward(1000)));
        // 1000 µs later the raw tick has wrapped to 499.
        assert_eq!(u.update(499), (u32::MAX as u64 + 500, TickStep::Forward(1000)));
        assert_eq!(u.update(1499), (u32::MAX as u64 + 1500, TickStep::Forward(1000)));
        assert_eq!(u.time_us(), (1u64 << 32) + 1499);
        // A second wrap: 2^32 µs further on, in 65.5 ms steps (each within MAX_FORWARD_US).
        let mut raw = 1499u32;
        for _ in 0..1 << 16 {
            raw = raw.wrapping_add(1 << 16);
            assert!(matches!(u.update(raw).1, TickStep::Forward(65_536)));
        }
        assert_eq!(u.time_us(), (2u64 << 32) + 1499);
    }

    #[test]
    fn stale_and_duplicate_ticks_are_reported_and_ignored() {
        let mut u = TickUnwrapper::new();
        u.update(10);
        u.update(2000);
        assert_eq!(u.update(2000), (2000, TickStep::Same));
        assert_eq!(u.update(1000), (1000, TickStep::Backward(1000)));
        // A stale tick from just before a wrap, after the wrap happened.
        let mut u = TickUnwrapper::new();
        u.update(u32::MAX - 10);
        u.update(5);
        assert_eq!(u.update(u32::MAX - 20).1, TickStep::Backward(26));
        assert_eq!(u.time_us(), u32::MAX as u64 + 6);
    }

    /// Feed `n` ticks `step` µs apart starting at `from`; returns the steps.
    fn feed(u: &mut TickUnwrapper, from: u32, step: u32, n: u32) -> Vec<TickStep> {
        (0..n).map(|i| u.update(from.wrapping_add(i * step)).1).collect()
    }

    #[test]
    fn a_tick_reset_is_followed_after_resync_after_consistent_ticks() {
        let mut u = TickUnwrapper::new();
        feed(&mut u, 1_000_000_000, 1000, 100);
        let before = u.time_us();
        // The MCU restarts: its tick starts again near 0 (a backward step of ~1000 s).
        let steps = feed(&mut u, 500, 1000, RESYNC_AFTER + 3);
        for s in &steps[..RESYNC_AFTER as usize - 1] {
            assert!(matches!(s, TickStep::Backward(_)), "{steps:?}");
        }
        assert_eq!(steps[RESYNC_AFTER as usize - 1], TickStep::Resync, "{steps:?}");
        assert!(steps[RESYNC_AFTER as usize..].iter().all(|s| *s == TickStep::Forward(1000)), "{steps:?}");
        assert_eq!(u.resyncs(), 1);
        // Robot time never goes back: it moved on by the span of the confirming ticks.
        let resync_time = before + (RESYNC_AFTER as u64 - 1) * 1000;
        assert_eq!(u.time_us(), resync_time + 3 * 1000);
    }

    #[test]
    fn one_tick_far_ahead_is_not_believed_and_later_ticks_keep_flowing() {
        let mut u = TickUnwrapper::new();
        feed(&mut u, 10_000, 1000, 10);
        let t = u.time_us();
        // One valid datagram 20 minutes ahead.
        assert_eq!(u.update(10_000 + 10 * 1000 + 1_200_000_000).1, TickStep::Jump(1_200_000_000 + 1000));
        assert_eq!(u.time_us(), t, "a single far-ahead tick moved robot time");
        // The next ticks are on the old timeline and accepted as usual.
        let steps = feed(&mut u, 10_000 + 11 * 1000, 1000, 20);
        assert_eq!(steps[0], TickStep::Forward(2000));
        assert!(steps[1..].iter().all(|s| *s == TickStep::Forward(1000)), "{steps:?}");
        assert_eq!(u.resyncs(), 0);
    }

    #[test]
    fn a_long_gap_is_kept_once_confirmed() {
        let mut u = TickUnwrapper::new();
        feed(&mut u, 0, 1000, 10);
        let t = u.time_us();
        // The robot was silent for 2 s; its tick moved on.
        let steps = feed(&mut u, 9000 + 2_000_000, 1000, RESYNC_AFTER);
        assert_eq!(steps[0], TickStep::Jump(2_000_000));
        assert_eq!(*steps.last().unwrap(), TickStep::Resync);
        assert_eq!(u.time_us(), t + 2_000_000 + (RESYNC_AFTER as u64 - 1) * 1000);
    }

    #[test]
    fn interleaved_stale_datagrams_never_resync() {
        let mut u = TickUnwrapper::new();
        let mut raw = 5_000_000u32;
        u.update(raw);
        for _ in 0..1000 {
            // A duplicate and a reordered one around every good tick.
            raw += 1000;
            assert_eq!(u.update(raw).1, TickStep::Forward(1000));
            assert_eq!(u.update(raw).1, TickStep::Same);
            assert!(matches!(u.update(raw - 500).1, TickStep::Backward(500)));
        }
        assert_eq!(u.resyncs(), 0);
        assert_eq!(u.time_us(), 5_000_000 + 1000 * 1000);
    }
}
