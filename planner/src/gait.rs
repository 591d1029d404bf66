//! A walking target: a recorded gait (the `gait_reference` file, issue 14) as a long
//! [`HybridReference`] with its transitions, for HiLQR MPC to track (issue 17, IV-A).
//!
//! The recording is in the topic layout (the SDK chart: quaternion x, y, z, w, joints in SDK
//! order, base velocities in the base frame); [`Gait::reference`] converts each knot to the
//! model's chart once. Every confirmed contact change becomes an [`Event`] of its knot with
//! the recorded x⁻ / x⁺ and the masks before and after it, so the target's hybrid segments are
//! the recorded stance sequence and its extensions (the hybrid cost update for early and late
//! touchdowns) start from the recorded pre- and post-event states.
//!
//! Each extension is computed only for the few knots the cost may compare with (the cost's
//! `max_extension`): a 10 s trot has ~200 segments, and full-horizon extensions of each would
//! cost seconds and ~100 MB at start-up for states the cost never reads.

use crate::system::{Torques, A1};
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::integrator::Event;
use hilqr::mpc::{HybridReference, ReferenceError};
use hilqr::{IntegratorSettings, Trajectory};
use robot::{NQ, NUM_LEGS, NUM_MOTORS, NV, NX};

/// One knot of a recorded gait, topic layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitKnot {
    /// Configuration at the knot's start (19).
    pub q: [f64; NQ],
    /// Velocity at the knot's start (18).
    pub v: [f64; NV],
    /// Mean applied joint torque over the knot, SDK order.
    pub u: [f64; NUM_MOTORS],
    /// Contact mask at the knot's start (bit i = SDK leg i).
    pub mask: u8,
    /// Mean foot forces over the knot, world frame, N (SDK leg order).
    pub grf: [[f64; 3]; NUM_LEGS],
}

/// One confirmed contact change of a recorded gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitEvent {
    /// Knot whose interval holds the event.
    pub knot: usize,
    /// Event time, s (the gait's clock).
    pub t: f64,
    /// Mask before.
    pub from: u8,
    /// Mask after.
    pub to: u8,
    /// State before (q, v, topic layout).
    pub q_minus: [f64; NQ],
    /// See `q_minus`.
    pub v_minus: [f64; NV],
    /// State after.
    pub q_plus: [f64; NQ],
    /// See `q_plus`.
    pub v_plus: [f64; NV],
}

/// A recorded gait: uniform knots from t = 0, the events between them, the state after the
/// last knot and the input that holds the robot past the end.
#[derive(Clone, Debug, PartialEq)]
pub struct Gait {
    /// Knot interval, s.
    pub dt: f64,
    /// The knots.
    pub knots: Vec<GaitKnot>,
    /// The events, in time order.
    pub events: Vec<GaitEvent>,
    /// State after the last knot (q, v).
    pub terminal: ([f64; NQ], [f64; NV]),
    /// Input past the end (SDK order).
    pub hold_u: [f64; NUM_MOTORS],
}

/// Why a gait cannot be a target.
#[derive(Debug, thiserror::Error)]
pub enum GaitError {
    /// Too few knots, a bad Δ, an event outside its knot or masks that do not chain.
    #[error("gait: {0}")]
    Invalid(String),
    /// The converted target.
    #[error(transparent)]
    Reference(#[from] ReferenceError),
}

impl Gait {
    /// Checks the recording: at least two knots, Δ > 0, events in time order inside their
    /// knots, each knot's mask the previous one's after its events.
    pub fn validate(&self) -> Result<(), GaitError> {
        let bad = |s: String| Err(GaitError::Invalid(s));
        if self.knots.len() < 2 || !(self.dt.is_finite() && self.dt > 0.0) {
            return bad(format!("{} knots of {} s", self.knots.len(), self.dt));
        }
        let mut mask = self.knots[0].mask;
        let mut e = 0;
        for k in 0..self.knots.len() {
            if self.knots[k].mask != mask {
                return bad(format!("knot {k}: mask {:#06b} is not the previous mask {mask:#06b} after its events", self.knots[k].mask));
            }
            while e < self.events.len() && self.events[e].knot == k {
                let ev = &self.events[e];
                let (t0, t1) = (k as f64 * self.dt, (k + 1) as f64 * self.dt);
                if ev.from != mask || !(ev.t >= t0 - 1e-9 && ev.t <= t1 + 1e-9) {
                    return bad(format!(
                        "event {e} (t = {} s, {:#06b} → {:#06b}) does not fit knot {k} [{t0}, {t1}] with mask {mask:#06b}",
                        ev.t, ev.from, ev.to
                    ));
                }
                mask = ev.to;
                e += 1;
            }
        }
        if e != self.events.len() {
            return bad(format!("event {e} lies outside the knots or out of order"));
        }
        Ok(())
    }

    /// Duration of the knots, s.
    pub fn duration(&self) -> f64 {
        self.knots.len() as f64 * self.dt
    }

    /// The target in the model's chart, its extensions computed `extension_knots` knots deep.
    pub fn reference(&self, a1: &A1, extension_knots: usize) -> Result<HybridReference<StanceSet, NX, NUM_MOTORS>, GaitError> {
        self.validate()?;
        let chart = a1.chart();
        let n = self.knots.len();
        let mut traj = Trajectory::new(n, 0.0, self.dt, mode(self.knots[0].mask), 4);
        for (k, kn) in self.knots.iter().enumerate() {
            traj.xs[k] = chart.state_to_model(&kn.q, &kn.v);
            traj.us[k] = chart.input_to_model(&kn.u);
            traj.modes[k] = mode(kn.mask);
        }
        traj.xs[n] = chart.state_to_model(&self.terminal.0, &self.terminal.1);
        traj.modes[n] = match self.events.last() {
            Some(e) if e.knot + 1 >= n => mode(e.to),
            _ => traj.modes[n - 1],
        };
        for ev in &self.events {
            let event = Event {
                t: ev.t,
                tau: (ev.t - ev.knot as f64 * self.dt).clamp(0.0, self.dt),
                x_minus: chart.state_to_model(&ev.q_minus, &ev.v_minus),
                x_plus: chart.state_to_model(&ev.q_plus, &ev.v_plus),
                from: mode(ev.from),
                to: mode(ev.to),
                at_start: false,
            };
            traj.events[ev.knot].push(event);
        }
        let hold: Torques = chart.input_to_model(&self.hold_u);
        let segments = self.events.len() + 2;
        Ok(HybridReference::with_extension_window(a1, &IntegratorSettings::default(), traj, hold, segments, extension_knots)?)
    }

    /// Foot forces of knot k (past the end: the last knot's), flattened per SDK leg.
    pub fn grf(&self, k: usize) -> [f64; 3 * NUM_LEGS] {
        let g = &self.knots[k.min(self.knots.len() - 1)].grf;
        std::array::from_fn(|i| g[i / 3][i % 3])
    }
}

/// The stance set of a contact mask (bit i = SDK leg i).
fn mode(mask: u8) -> StanceSet {
    StanceSet::from_mask(u32::from(mask))
}

/// The state of a gait knot in the model's chart.
pub fn knot_state(a1: &A1, kn: &GaitKnot) -> State {
    a1.chart().state_to_model(&kn.q, &kn.v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(mask: u8) -> GaitKnot {
        let mut q = [0.0; NQ];
        q[2] = 0.3;
        q[6] = 1.0;
        q[7..].copy_from_slice(&robot::STAND_POSE);
        GaitKnot { q, v: [0.0; NV], u: [0.0; NUM_MOTORS], mask, grf: [[0.0; 3]; NUM_LEGS] }
    }

    fn event(knot: usize, t: f64, from: u8, to: u8) -> GaitEvent {
        let k = super::tests::knot(from);
        GaitEvent { knot, t, from, to, q_minus: k.q, v_minus: k.v, q_plus: k.q, v_plus: k.v }
    }

    #[test]
    fn masks_must_chain_through_the_events() {
        let mut g = Gait {
            dt: 0.01,
            knots: vec![knot(0b1111), knot(0b1110), knot(0b1110)],
            events: vec![event(0, 0.005, 0b1111, 0b1110)],
            terminal: (knot(0).q, [0.0; NV]),
            hold_u: [0.0; 12],
        };
        g.validate().unwrap();
        g.events[0].to = 0b1101;
        assert!(g.validate().unwrap_err().to_string().contains("knot 1"), "a liftoff of the wrong foot is refused");
        g.events[0].to = 0b1110;
        g.events[0].t = 0.015;
        assert!(g.validate().is_err(), "an event outside its knot is refused");
    }

    #[test]
    fn the_reference_has_the_recorded_modes_and_one_segment_per_event() {
        let a1 = A1::a1().unwrap();
        let g = Gait {
            dt: 0.01,
            knots: vec![knot(0b1111), knot(0b1110), knot(0b1110)],
            events: vec![event(0, 0.005, 0b1111, 0b1110)],
            terminal: (knot(0).q, [0.0; NV]),
            hold_u: [0.0; 12],
        };
        let r = g.reference(&a1, 5).unwrap();
        assert_eq!(r.steps(), 3);
        assert_eq!(r.mode(0), StanceSet::ALL4);
        assert_eq!(r.mode(1), StanceSet::from_mask(0b1110));
        assert_eq!(r.mode(3), StanceSet::from_mask(0b1110));
        assert_eq!(r.extensions().segments.len(), 2);
        assert!((r.events(0)[0].tau - 0.005).abs() < 1e-12);
    }
}
