//! The lock-step gate (`wait-for-trajectory`): the paper pauses its simulation while the planner
//! computes (VI-B); so does the bridge. Every `gate-ms` of robot time the simulation holds at
//! the state it has just published until the LowCmd answering that state was computed from a
//! **final** plan that starts at or after it (`LowCmd::plan_final`, `plan_t0_robot_ns`, set by
//! the tracker, which re-answers a state when a new plan arrives).
//!
//! Liveness while gated: the wait is the planner's solve, so the bridge's command watchdog does
//! not fire; instead the gate gives up after `gate-timeout-ms` of wall clock (before the first
//! final plan ever: `gate-startup-timeout-ms`, which covers the planner's start-up). Giving up
//! is logged and *suspends* the gate: the stack then runs plain lock-step on whatever the
//! tracker answers (its stand fallback once the plan expires), and the gate resumes at the next
//! final plan (a restarted planner). This keeps a dead planner from freezing the simulation
//! while keeping every answered gate deterministic.

use std::time::{Duration, Instant};

/// What the gate says about the wait at one state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GateDecision {
    /// Not a gate time, or the gate is off or suspended: plain lock-step.
    Open,
    /// A final plan answered the state: advance.
    Passed,
    /// Keep waiting.
    Wait,
    /// Waited too long: the gate is now suspended; advance on plain lock-step rules.
    GaveUp,
}

/// The gate's state (no IPC: [`crate::run`] feeds it).
#[derive(Debug, Clone)]
pub struct Gate {
    enabled: bool,
    period_ns: u64,
    timeout: Duration,
    startup_timeout: Duration,
    suspended: bool,
    seen_final: bool,
    /// Start time of the newest final plan a valid LowCmd named; at suspension, the plan that
    /// failed to answer: only a later one resumes the gate.
    newest_final_t0_ns: Option<u64>,
    suspended_at_t0_ns: Option<u64>,
    waiting_since: Option<(u64, Instant)>,
    passed: u64,
    gave_up: u64,
    waited: Duration,
}

impl Gate {
    /// A gate every `period_ms` of robot time (off if `!enabled`).
    pub fn new(enabled: bool, period_ms: f64, timeout_ms: f64, startup_timeout_ms: f64) -> Self {
        Self {
            enabled,
            period_ns: (period_ms * 1e6).round().max(1.0) as u64,
            timeout: Duration::from_secs_f64(timeout_ms * 1e-3),
            startup_timeout: Duration::from_secs_f64(startup_timeout_ms * 1e-3),
            suspended: false,
            seen_final: false,
            newest_final_t0_ns: None,
            suspended_at_t0_ns: None,
            waiting_since: None,
            passed: 0,
            gave_up: 0,
            waited: Duration::ZERO,
        }
    }

    /// Whether the state at robot time `t_ns` is held until a final plan answers it.
    pub fn due(&self, t_ns: u64) -> bool {
        self.enabled && !self.suspended && t_ns % self.period_ns == 0
    }

    /// A valid LowCmd was offered, following a plan that starts at `plan_t0_ns`: a final plan
    /// newer than the one followed when the gate gave up resumes it. (The tracker keeps following
    /// the last final plan of a dead planner until it expires; that plan must not resume the gate.)
    pub fn observe(&mut self, plan_final: bool, plan_t0_ns: u64) {
        if plan_final {
            self.newest_final_t0_ns = Some(self.newest_final_t0_ns.map_or(plan_t0_ns, |t| t.max(plan_t0_ns)));
            if self.suspended && self.suspended_at_t0_ns.is_none_or(|t| plan_t0_ns > t) {
                self.suspended = false;
                tracing::info!("a final plan answered again: the lock-step gate resumes");
            }
            self.seen_final = true;
        }
    }

    /// The wait at state `t_ns` (published) given the last valid command: the robot time it
    /// answered, and its plan's start and finality.
    pub fn decide(&mut self, t_ns: u64, answered_ns: Option<u64>, plan_t0_ns: u64, plan_final: bool, now: Instant) -> GateDecision {
        if !self.due(t_ns) {
            return GateDecision::Open;
        }
        let since = match self.waiting_since {
            Some((t, since)) if t == t_ns => since,
            _ => {
                self.waiting_since = Some((t_ns, now));
                now
            }
        };
        if answered_ns.is_some_and(|a| a >= t_ns) && plan_final && plan_t0_ns >= t_ns {
            self.passed += 1;
            self.waited += now.saturating_duration_since(since);
            self.waiting_since = None;
            return GateDecision::Passed;
        }
        let limit = if self.seen_final { self.timeout } else { self.startup_timeout };
        if now.saturating_duration_since(since) > limit {
            self.suspended = true;
            self.suspended_at_t0_ns = self.newest_final_t0_ns;
            self.gave_up += 1;
            self.waited += now.saturating_duration_since(since);
            self.waiting_since = None;
            tracing::warn!(
                robot_time_s = t_ns as f64 * 1e-9,
                waited_ms = limit.as_secs_f64() * 1e3,
                "no final plan answered the state: lock-step gate suspended, advancing on the tracker's answers"
            );
            return GateDecision::GaveUp;
        }
        GateDecision::Wait
    }

    /// Gates passed, gates given up, total wall time spent waiting.
    pub fn counts(&self) -> (u64, u64, Duration) {
        (self.passed, self.gave_up, self.waited)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_until_a_final_plan_from_the_state_answers_it() {
        let mut g = Gate::new(true, 10.0, 100.0, 1000.0);
        let t0 = Instant::now();
        let k = 20_000_000; // 20 ms: a gate time
        assert!(g.due(k) && !g.due(k + 1_000_000));
        assert_eq!(g.decide(k + 1_000_000, None, 0, false, t0), GateDecision::Open);
        // The tracker's first answer (stand, no plan), then an intermediate iterate, then a final
        // plan from an older state: all keep the simulation waiting.
        assert_eq!(g.decide(k, Some(k), 0, false, t0), GateDecision::Wait);
        assert_eq!(g.decide(k, Some(k), k, false, t0), GateDecision::Wait);
        assert_eq!(g.decide(k, Some(k), k - 10_000_000, true, t0), GateDecision::Wait);
        // An answer to an older state with a new final plan does not count either.
        assert_eq!(g.decide(k, Some(k - 1_000_000), k, true, t0), GateDecision::Wait);
        assert_eq!(g.decide(k, Some(k), k, true, t0 + Duration::from_millis(50)), GateDecision::Passed);
        assert_eq!(g.counts().0, 1);
    }

    #[test]
    fn gives_up_after_the_timeout_and_resumes_on_the_next_final_plan() {
        let mut g = Gate::new(true, 10.0, 100.0, 1000.0);
        let t0 = Instant::now();
        // Before any final plan the start-up timeout applies.
        assert_eq!(g.decide(0, Some(0), 0, false, t0), GateDecision::Wait);
        assert_eq!(g.decide(0, Some(0), 0, false, t0 + Duration::from_millis(500)), GateDecision::Wait);
        assert_eq!(g.decide(0, Some(0), 0, false, t0 + Duration::from_millis(1001)), GateDecision::GaveUp);
        assert!(!g.due(10_000_000), "suspended");
        g.observe(true, 0);
        assert!(g.due(10_000_000), "resumed by a final plan");
        // Once a final plan has been seen, the shorter timeout applies.
        let t1 = t0 + Duration::from_secs(2);
        assert_eq!(g.decide(10_000_000, Some(10_000_000), 0, false, t1), GateDecision::Wait);
        assert_eq!(g.decide(10_000_000, Some(10_000_000), 0, false, t1 + Duration::from_millis(101)), GateDecision::GaveUp);
        assert_eq!(g.counts().1, 2);
    }

    #[test]
    fn the_last_plan_of_a_dead_planner_does_not_resume_the_gate() {
        let mut g = Gate::new(true, 10.0, 100.0, 1000.0);
        let t0 = Instant::now();
        let k = 1_000_000_000;
        g.observe(true, k);
        assert_eq!(g.decide(k, Some(k), k, true, t0), GateDecision::Passed);
        // The planner dies: the tracker keeps answering from the plan that started at k.
        let k2 = k + 10_000_000;
        g.observe(true, k);
        assert_eq!(g.decide(k2, Some(k2), k, true, t0), GateDecision::Wait);
        assert_eq!(g.decide(k2, Some(k2), k, true, t0 + Duration::from_millis(101)), GateDecision::GaveUp);
        g.observe(true, k);
        assert!(!g.due(k2 + 10_000_000), "the old plan resumed the gate");
        // A restarted planner's first final plan resumes it.
        g.observe(true, k2 + 500_000_000);
        assert!(g.due(k2 + 510_000_000));
    }

    #[test]
    fn an_off_gate_never_holds() {
        let mut g = Gate::new(false, 10.0, 100.0, 1000.0);
        assert_eq!(g.decide(0, None, 0, false, Instant::now()), GateDecision::Open);
    }
}
