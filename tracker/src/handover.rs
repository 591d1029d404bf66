//! Which plan the tracker follows when a plan may start after the robot's time.
//!
//! A planner that plans from a predicted state (`real-time-lead-ms` of the planner) publishes
//! plans whose knot 0 lies ahead of the robot: the state it expects the robot to reach while the
//! solve runs, by following the plan it has now. Such a plan must not interrupt that plan (the
//! tracker would otherwise find the robot's time before the new plan's start and fall back to
//! standing); it waits and takes over at its start. A plan that starts at or before the robot's
//! time, or that arrives when the current plan no longer covers the robot's time, takes over at
//! once, as every plan did before.

use msgs::Trajectory;
use std::ops::Deref;

/// The current plan and at most one waiting plan (the newest).
#[derive(Debug)]
pub struct Handover<P> {
    current: Option<P>,
    pending: Option<P>,
}

impl<P> Default for Handover<P> {
    fn default() -> Self {
        Self { current: None, pending: None }
    }
}

impl<P: Deref<Target = Trajectory>> Handover<P> {
    /// A new plan arrived; `now_ns` is the robot time of the estimate being answered.
    pub fn offer(&mut self, plan: P, now_ns: u64) {
        let covered = self.current.as_ref().is_some_and(|c| c.knot_at(now_ns).is_some());
        if now_ns < plan.t0_robot_ns && covered {
            self.pending = Some(plan);
        } else {
            self.current = Some(plan);
            self.pending = None;
        }
    }

    /// The plan to follow at robot time `now_ns` (a waiting plan whose start has come, or whose
    /// predecessor has run out, takes over first).
    pub fn at(&mut self, now_ns: u64) -> Option<&P> {
        let due = self.pending.as_ref().is_some_and(|p| p.t0_robot_ns <= now_ns || self.current.as_ref().is_none_or(|c| c.knot_at(now_ns).is_none()));
        if due {
            self.current = self.pending.take();
        }
        self.current.as_ref()
    }

    /// Whether a plan waits for its start.
    pub fn has_pending(&self) -> bool {
        self.pending.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(id: u64, t0_ms: u64, knots: u32) -> Box<Trajectory> {
        let mut t = Trajectory::new_boxed();
        t.trajectory_id = id;
        t.t0_robot_ns = t0_ms * 1_000_000;
        t.knot_dt = 0.01;
        t.knot_count = knots;
        t
    }

    const MS: u64 = 1_000_000;

    #[test]
    fn a_plan_that_starts_ahead_waits_for_its_start_while_the_current_one_covers_the_robot() {
        let mut h = Handover::default();
        h.offer(plan(1, 0, 50), 0);
        assert_eq!(h.at(10 * MS).map(|p| p.trajectory_id), Some(1));
        // Planned at 10 ms for 60 ms, arriving at 40 ms: plan 1 goes on until 60 ms.
        h.offer(plan(2, 60, 50), 40 * MS);
        assert!(h.has_pending());
        assert_eq!(h.at(40 * MS).map(|p| p.trajectory_id), Some(1));
        assert_eq!(h.at(59 * MS).map(|p| p.trajectory_id), Some(1));
        assert_eq!(h.at(60 * MS).map(|p| p.trajectory_id), Some(2));
        assert!(!h.has_pending());
    }

    #[test]
    fn a_late_plan_takes_over_at_once_and_the_newest_waiting_plan_wins() {
        let mut h = Handover::default();
        h.offer(plan(1, 0, 50), 0);
        // Its start has passed: at once (what every plan without a lead does).
        h.offer(plan(2, 30, 50), 45 * MS);
        assert_eq!(h.at(45 * MS).map(|p| p.trajectory_id), Some(2));
        h.offer(plan(3, 90, 50), 50 * MS);
        h.offer(plan(4, 80, 50), 55 * MS);
        assert_eq!(h.at(79 * MS).map(|p| p.trajectory_id), Some(2));
        assert_eq!(h.at(80 * MS).map(|p| p.trajectory_id), Some(4), "the newest waiting plan replaced the older one");
    }

    #[test]
    fn a_waiting_plan_takes_over_when_the_current_one_runs_out_or_none_is_there() {
        let mut h = Handover::default();
        // No current plan: a plan ahead is current at once (the law stands until its start).
        h.offer(plan(1, 100, 5), 0);
        assert!(!h.has_pending());
        assert_eq!(h.at(0).map(|p| p.trajectory_id), Some(1));
        // Plan 1 covers 100..150 ms; plan 2 starts at 200 ms: it waits until 1 runs out.
        h.offer(plan(2, 200, 5), 120 * MS);
        assert_eq!(h.at(149 * MS).map(|p| p.trajectory_id), Some(1));
        assert_eq!(h.at(150 * MS).map(|p| p.trajectory_id), Some(2));
    }
}
