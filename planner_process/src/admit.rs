//! Which estimates the planner plans from, and when it withholds plans.
//!
//! A plan is only as good as the state it starts from, so the planner never plans from, and
//! never publishes while the newest input is:
//! - **invalid** (non-finite, a bad quaternion: the subscriber's validation rejects it; the
//!   process reports it here with [`Admission::rejected`]);
//! - **stale**: the estimator flags `HEALTH_STALE_INPUT` (it lost the robot), or, in real
//!   time, the estimate is older than `max-estimate-age-ms` when it arrives;
//! - a **repeated** robot time (nothing new to plan from; not bad data). A backwards jump is
//!   planned from, but the MPC then starts from the target rather than the shifted plan.
//!
//! The next good estimate clears the hold. While held, the tracker keeps following the last
//! plan and falls back to standing when it runs out (its planner timeout).

use crate::config::{Clock, PlannerConfig};
use msgs::{EstimatedState, HEALTH_STALE_INPUT, HEALTH_TIME_RESET};

/// Why an estimate starts no solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skip {
    /// The estimator says its input is stale.
    Stale,
    /// Older than the age limit on arrival (real time).
    TooOld,
    /// Robot time not after the last planned-from estimate.
    NotNewer,
    /// Lock-step: not on the gate grid.
    OffGrid,
}

impl std::fmt::Display for Skip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Skip::Stale => "the estimator flags its input stale",
            Skip::TooOld => "the estimate is older than max-estimate-age-ms",
            Skip::NotNewer => "robot time did not advance",
            Skip::OffGrid => "not on the lock-step gate grid",
        })
    }
}

/// Whether an estimate withholds publication (bad data) or is merely not planned from.
impl Skip {
    /// Bad data: plans are withheld until a good estimate arrives.
    pub fn withholds(self) -> bool {
        matches!(self, Skip::Stale | Skip::TooOld)
    }
}

/// The admission state.
#[derive(Clone, Debug)]
pub struct Admission {
    clock: Clock,
    grid_ns: u64,
    max_age_ns: u64,
    last_t_ns: Option<u64>,
    held: bool,
    /// The last admitted estimate jumped back in robot time (the MPC restarts cold).
    pub time_reset: bool,
}

impl Admission {
    /// From the settings.
    pub fn new(cfg: &PlannerConfig, clock: Clock) -> Self {
        Self {
            clock,
            grid_ns: (cfg.solve_grid_ms * 1e6).round() as u64,
            max_age_ns: (cfg.max_estimate_age_ms * 1e6).round() as u64,
            last_t_ns: None,
            held: false,
            time_reset: false,
        }
    }

    /// An estimate was rejected by validation (NaN, ...): hold.
    pub fn rejected(&mut self) {
        self.held = true;
    }

    /// Whether plans are withheld now.
    pub fn held(&self) -> bool {
        self.held
    }

    /// Judges a valid estimate received at monotonic time `now_ns`. `Ok(())`: plan from it.
    pub fn consider(&mut self, est: &EstimatedState, now_ns: u64) -> Result<(), Skip> {
        let verdict = self.judge(est, now_ns);
        match verdict {
            Err(s) if s.withholds() => self.held = true,
            // A good estimate clears the hold even when it is not one to plan from.
            _ => self.held = false,
        }
        if verdict.is_ok() {
            self.time_reset = self.last_t_ns.is_some_and(|t| est.robot_time_ns < t) || est.has_health(HEALTH_TIME_RESET);
            self.last_t_ns = Some(est.robot_time_ns);
        }
        verdict
    }

    fn judge(&self, est: &EstimatedState, now_ns: u64) -> Result<(), Skip> {
        if est.has_health(HEALTH_STALE_INPUT) {
            return Err(Skip::Stale);
        }
        if self.clock == Clock::RealTime && now_ns.saturating_sub(est.header.stamp_ns) > self.max_age_ns {
            return Err(Skip::TooOld);
        }
        let reset = est.has_health(HEALTH_TIME_RESET);
        if !reset && self.last_t_ns.is_some_and(|t| est.robot_time_ns == t) {
            return Err(Skip::NotNewer);
        }
        if self.clock == Clock::LockStep && self.grid_ns > 0 && est.robot_time_ns % self.grid_ns != 0 {
            return Err(Skip::OffGrid);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(t_ms: u64) -> EstimatedState {
        let mut e = EstimatedState::default();
        e.robot_time_ns = t_ms * 1_000_000;
        e.header.stamp_ns = 1_000_000_000;
        e
    }

    #[test]
    fn a_stale_estimate_holds_plans_until_a_good_one_arrives() {
        let mut a = Admission::new(&PlannerConfig::default(), Clock::LockStep);
        assert_eq!(a.consider(&est(10), 0), Ok(()));
        let mut s = est(20);
        s.health_flags = HEALTH_STALE_INPUT;
        assert_eq!(a.consider(&s, 0), Err(Skip::Stale));
        assert!(a.held());
        assert_eq!(a.consider(&est(21), 0), Err(Skip::OffGrid));
        assert!(!a.held(), "a good estimate clears the hold even off the grid");
    }

    #[test]
    fn a_rejected_estimate_holds_plans() {
        let mut a = Admission::new(&PlannerConfig::default(), Clock::RealTime);
        a.rejected();
        assert!(a.held());
        assert_eq!(a.consider(&est(10), 1_000_000_000), Ok(()));
        assert!(!a.held());
    }

    #[test]
    fn real_time_refuses_old_estimates_and_lock_step_does_not() {
        let cfg = PlannerConfig::default();
        let late = 1_000_000_000 + 60_000_000;
        assert_eq!(Admission::new(&cfg, Clock::RealTime).consider(&est(10), late), Err(Skip::TooOld));
        assert_eq!(Admission::new(&cfg, Clock::LockStep).consider(&est(10), late), Ok(()));
    }

    #[test]
    fn repeated_times_are_skipped_and_a_backwards_jump_restarts() {
        let mut a = Admission::new(&PlannerConfig::default(), Clock::RealTime);
        let now = 1_000_000_000;
        assert_eq!(a.consider(&est(30), now), Ok(()));
        assert_eq!(a.consider(&est(30), now), Err(Skip::NotNewer));
        assert_eq!(a.consider(&est(10), now), Ok(()));
        assert!(a.time_reset);
        assert_eq!(a.consider(&est(11), now), Ok(()));
        assert!(!a.time_reset);
    }
}
