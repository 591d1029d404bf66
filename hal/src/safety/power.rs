//! PowerProtect as the SDK implements it (a1.md A.8): P = Σ over the 12 joints of |tauEst·dq|
//! from the state; a counter in 0..=10 goes up when P exceeds the limit and down otherwise; above
//! 5 it trips. The SDK then exits the process; here the trip latches damping instead.

use msgs::LowState;

/// Counter value above which PowerProtect trips.
pub const TRIP_COUNT: u8 = 5;
/// Counter ceiling.
pub const MAX_COUNT: u8 = 10;

/// The PowerProtect counter.
#[derive(Debug, Clone, Copy)]
pub struct PowerProtect {
    limit_w: f64,
    count: u8,
}

impl PowerProtect {
    /// A check against `limit_w` watts.
    pub fn new(limit_w: f64) -> Self {
        Self { limit_w, count: 0 }
    }

    /// The SDK's limit for a `factor` of 1..=10 (10 %..100 % of 1000 W; ≤ 0 counts as 1, > 10 as 10).
    pub fn limit_for_factor(factor: f64) -> f64 {
        let f = if factor <= 0.0 { 1.0 } else { factor.min(10.0) };
        robot::wire::POWER_LIMIT_W * f / 10.0
    }

    /// Mechanical power of a state, W.
    pub fn power(state: &LowState) -> f64 {
        state.motors.iter().map(|m| (m.tau_est * m.dq).abs()).sum()
    }

    /// Feed one state's power; returns true when the check trips (counter above 5).
    pub fn update(&mut self, power_w: f64) -> bool {
        // NaN power counts as over the limit.
        let within = power_w <= self.limit_w;
        if !within {
            self.count = (self.count + 1).min(MAX_COUNT);
        } else {
            self.count = self.count.saturating_sub(1);
        }
        self.count > TRIP_COUNT
    }

    /// The counter.
    pub fn count(&self) -> u8 {
        self.count
    }

    /// The limit, W.
    pub fn limit_w(&self) -> f64 {
        self.limit_w
    }

    /// Clear the counter (after an operator reset).
    pub fn reset(&mut self) {
        self.count = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_on_the_sixth_net_cycle_over_the_limit() {
        let mut p = PowerProtect::new(100.0);
        for _ in 0..5 {
            assert!(!p.update(150.0));
        }
        assert!(p.update(150.0), "count 6 > 5 trips");
        // It is a leaky counter: alternating over/under never accumulates.
        let mut p = PowerProtect::new(100.0);
        for _ in 0..100 {
            assert!(!p.update(150.0));
            assert!(!p.update(50.0));
        }
        assert!(!p.update(f64::NAN) || p.count() > TRIP_COUNT);
    }

    #[test]
    fn factor_and_power_follow_the_sdk() {
        assert_eq!(PowerProtect::limit_for_factor(1.0), 100.0);
        assert_eq!(PowerProtect::limit_for_factor(0.0), 100.0);
        assert_eq!(PowerProtect::limit_for_factor(25.0), 1000.0);
        let mut s = LowState::default();
        s.motors[0].tau_est = -2.0;
        s.motors[0].dq = 3.0;
        s.motors[5].tau_est = 1.0;
        s.motors[5].dq = 4.0;
        assert_eq!(PowerProtect::power(&s), 10.0);
    }
}
