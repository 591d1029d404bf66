//! Unwrapping the A1's 32-bit µs tick (wraps every 71.6 minutes) into a 64-bit robot time.

/// How a tick relates to the previous one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickStep {
    /// The first tick seen.
    First,
    /// Later than the previous tick by this many µs (wrap-around included).
    Forward(u64),
    /// Equal to the previous tick (a duplicate state).
    Same,
    /// Earlier than the previous tick by this many µs: a reordered or replayed datagram.
    Backward(u64),
}

/// Extends the wrapping u32 tick to u64 µs. The step between two ticks is taken as the signed
/// 32-bit difference, so a forward step of up to 2³¹ µs (35 minutes) across the wrap is read
/// correctly, and a small backward step (a stale datagram) is recognised instead of being taken
/// for a 71-minute jump.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickUnwrapper {
    last_raw: Option<u32>,
    time_us: u64,
}

impl TickUnwrapper {
    /// A new unwrapper; the first tick maps to itself.
    pub fn new() -> Self {
        Self::default()
    }

    /// Look at `tick` without accepting it: what step would it be, and at which unwrapped time.
    pub fn peek(&self, tick: u32) -> (u64, TickStep) {
        match self.last_raw {
            None => (tick as u64, TickStep::First),
            Some(last) => {
                let delta = tick.wrapping_sub(last) as i32;
                match delta {
                    0 => (self.time_us, TickStep::Same),
                    d if d > 0 => (self.time_us + d as u64, TickStep::Forward(d as u64)),
                    d => {
                        let back = d.unsigned_abs() as u64;
                        (self.time_us.saturating_sub(back), TickStep::Backward(back))
                    }
                }
            }
        }
    }

    /// Accept `tick` if it moves time forward (or is the first); returns the unwrapped µs and the
    /// step. Same and backward ticks are reported and do not change the state.
    pub fn update(&mut self, tick: u32) -> (u64, TickStep) {
        let (t, step) = self.peek(tick);
        if matches!(step, TickStep::First | TickStep::Forward(_)) {
            self.last_raw = Some(tick);
            self.time_us = t;
        }
        (t, step)
    }

    /// The current unwrapped time, µs.
    pub fn time_us(&self) -> u64 {
        self.time_us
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
        // A second wrap: 2^32 further on, 1000 µs at a time in big strides.
        let mut raw = 1499u32;
        for _ in 0..4 {
            raw = raw.wrapping_add(1 << 30);
            u.update(raw);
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
}
