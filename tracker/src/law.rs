//! The tracking law (paper IV-D): at each estimate, find the knot by robot time, hold its u and K
//! (zero-order hold, as the planner's rollouts do), interpolate the reference state on the
//! manifold within a hybrid segment, and apply u = u_ref + K·(x ⊖ x_ref), then split it for the
//! motor boards, whose targets are the reference one board step ahead
//! ([`DEFAULT_BOARD_LOOKAHEAD_S`]).
//!
//! Mode mismatch (III-D), from the plan's transition records:
//! - **late** (the plan's event has passed, the robot is still in the pre-event contact mode):
//!   follow the record's forward extension, with the input and gains of the pre-event segment's
//!   boundary knot;
//! - **early** (the robot is already in the next segment's mode): follow the backward extension of
//!   that segment, with the input and gains of its first knot;
//! - **no segment has the robot's mode**: hold the last knot that matched — once the mismatch has
//!   lasted [`MISMATCH_HOLD_AFTER_NS`] of robot time. A shorter flicker of one foot's contact flag
//!   (a lightly loaded foot while swaying) keeps following the plan's own knot: freezing the
//!   reference on every flicker stalls it and makes it jump when the flag returns.

use dynamics::Model;
use msgs::{EstimatedState, Knot, MotorCmd, Trajectory, EXTENSION_KNOTS};
use robot::{NDX, NQ, NUM_MOTORS, NV, NX};

use crate::chart::{Chart, QSdk, VSdk};
use crate::split::split;
use crate::stand::StandReference;

/// How long an unexplained contact-mode mismatch must last before the last matching knot is held, ns.
pub const MISMATCH_HOLD_AFTER_NS: u64 = 20_000_000;

/// How far ahead of the estimate the boards' targets are taken by default, s: one tick of the
/// 1 kHz loop. The board (the simulator's, evaluated at the end of its 1 ms step) applies its PD
/// after the joint has moved; with the reference at that time as target it adds nothing along
/// the plan, which is what the planner's rollouts assume (`planner::rollout`'s
/// `board_lookahead`). With the sample's reference it would oppose the planned motion by
/// kp·h·v + kd·Δv.
pub const DEFAULT_BOARD_LOOKAHEAD_S: f64 = 0.001;

/// Which part of the plan the law followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Following {
    /// The knot's own state (interpolated within its segment).
    Nominal,
    /// A late event: the forward extension of the pre-event segment.
    ForwardExtension,
    /// An early event: the backward extension of the next segment.
    BackwardExtension,
    /// No segment matches the contact mode: the last matching knot.
    LastMatching,
    /// The stand reference.
    Stand,
}

/// One tick's output.
#[derive(Debug, Clone, Copy)]
pub struct LawOutput {
    /// Motor commands, SDK order.
    pub motors: [MotorCmd; NUM_MOTORS],
    /// Active knot of the plan (None for the stand).
    pub knot: Option<usize>,
    /// What was followed.
    pub following: Following,
    /// x ⊖ x_ref.
    pub error: [f64; NDX],
}

#[derive(Debug, Clone, Copy)]
struct Held {
    q: QSdk,
    v: VSdk,
    knot: usize,
    trajectory_id: u64,
}

/// The tracking law with its scratch (no allocation per tick).
pub struct TrackingLaw {
    model: Model<f64>,
    chart: Chart,
    last_matching: Option<Held>,
    /// Robot time at which the current unexplained mismatch began.
    mismatch_since: Option<u64>,
    board_lookahead_s: f64,
}

fn split_x(x: &[f64; NX]) -> (QSdk, VSdk) {
    let mut q = [0.0; NQ];
    let mut v = [0.0; NV];
    q.copy_from_slice(&x[..NQ]);
    v.copy_from_slice(&x[NQ..]);
    (q, v)
}

impl TrackingLaw {
    /// A law over `model` (the A1).
    pub fn new(model: Model<f64>, map: dynamics::MotorMap) -> Self {
        let chart = Chart::new(&model, map);
        Self { model, chart, last_matching: None, mismatch_since: None, board_lookahead_s: DEFAULT_BOARD_LOOKAHEAD_S }
    }

    /// Takes the boards' targets `s` seconds ahead of the estimate (0: at the estimate).
    pub fn with_board_lookahead(mut self, s: f64) -> Self {
        self.board_lookahead_s = if s.is_finite() { s.max(0.0) } else { 0.0 };
        self
    }

    /// The law at (x_ref, u_ref, K), split for boards whose targets are `target` (the reference
    /// at the time the boards evaluate their PD).
    fn apply(
        &mut self,
        reference: (&QSdk, &VSdk),
        target: (&QSdk, &VSdk),
        u_ref: &[f64; NUM_MOTORS],
        k: &[f64],
        est: &EstimatedState,
    ) -> ([MotorCmd; NUM_MOTORS], [f64; NDX]) {
        let (q, v) = est.to_qv();
        let dx = self.chart.state_difference(&self.model, reference.0, reference.1, &q, &v);
        let u: [f64; NUM_MOTORS] = std::array::from_fn(|i| u_ref[i] + (0..NDX).map(|j| k[i * NDX + j] * dx[j]).sum::<f64>());
        let q_des: [f64; NUM_MOTORS] = std::array::from_fn(|i| target.0[7 + i]);
        let dq_des: [f64; NUM_MOTORS] = std::array::from_fn(|i| target.1[6 + i]);
        (split(&u, k, &dx, &q_des, &dq_des), dx)
    }

    /// Track the stand reference.
    pub fn stand(&mut self, r: &StandReference, est: &EstimatedState) -> LawOutput {
        let (motors, error) = self.apply((&r.q, &r.v), (&r.q, &r.v), &r.u, &r.k, est);
        LawOutput { motors, knot: None, following: Following::Stand, error }
    }

    /// Track `plan` at the estimate's robot time; `None` when that time is outside the plan
    /// (not started, or expired): the caller falls back to standing.
    pub fn track(&mut self, plan: &Trajectory, est: &EstimatedState) -> Option<LawOutput> {
        let t = est.robot_time_ns;
        let k = plan.knot_at(t)?;
        let knots = plan.knots();
        let dt = plan.knot_dt;
        let t_rel = (t - plan.t0_robot_ns) as f64 * 1e-9;
        let m_est = est.contact_mask;
        let kn = &knots[k];
        let matches = kn.contact_mask == m_est;
        if matches {
            self.mismatch_since = None;
        }
        // (reference, the boards' target): they differ only where the reference moves, inside a
        // segment; a held state or an extension state is its own target.
        let (q_ref, v_ref, target, ref_knot, following) = if matches {
            let in_segment =
                k + 1 < knots.len() && knots[k + 1].contact_mask == kn.contact_mask && !plan.transitions().iter().any(|tr| tr.knot_index as usize == k);
            let (q0, v0) = (kn.q, kn.v);
            let ((q, v), target) = if in_segment {
                let at = |t: f64| ((t - k as f64 * dt) / dt).clamp(0.0, 1.0);
                let (q1, v1) = (&knots[k + 1].q, &knots[k + 1].v);
                let now = self.chart.interpolate(&self.model, &q0, &v0, q1, v1, at(t_rel));
                let ahead = self.chart.interpolate(&self.model, &q0, &v0, q1, v1, at(t_rel + self.board_lookahead_s));
                (now, ahead)
            } else {
                ((q0, v0), (q0, v0))
            };
            self.last_matching = Some(Held { q: kn.q, v: kn.v, knot: k, trajectory_id: plan.trajectory_id });
            (q, v, target, k, Following::Nominal)
        } else if let Some((q, v, j)) = self.late(plan, t_rel, m_est) {
            (q, v, (q, v), j, Following::ForwardExtension)
        } else if let Some((q, v, j)) = self.early(plan, knots, t_rel, m_est, k) {
            (q, v, (q, v), j, Following::BackwardExtension)
        } else {
            let since = *self.mismatch_since.get_or_insert(t);
            match self.last_matching.filter(|h| h.trajectory_id == plan.trajectory_id) {
                Some(h) if t.saturating_sub(since) >= MISMATCH_HOLD_AFTER_NS => (h.q, h.v, (h.q, h.v), h.knot, Following::LastMatching),
                Some(_) => (kn.q, kn.v, (kn.q, kn.v), k, Following::Nominal),
                None => (kn.q, kn.v, (kn.q, kn.v), k, Following::LastMatching),
            }
        };
        let r: &Knot = &knots[ref_knot];
        let (motors, error) = self.apply((&q_ref, &v_ref), (&target.0, &target.1), &r.u, &r.k, est);
        Some(LawOutput { motors, knot: Some(k), following, error })
    }

    /// The most recent past event whose pre-event mode is the robot's: its forward extension.
    fn late(&self, plan: &Trajectory, t_rel: f64, m_est: u8) -> Option<(QSdk, VSdk, usize)> {
        let tr = plan.transitions().iter().filter(|tr| tr.time_s <= t_rel).filter(|tr| tr.mask_before == m_est).last()?;
        let since = t_rel - tr.time_s;
        // The extension holds EXTENSION_KNOTS states, one per knot after the event; past them the
        // plan says nothing about the old mode, so the extension is not followed (no time bound
        // would hold its last state for as long as the robot stays in the old mode).
        if since >= EXTENSION_KNOTS as f64 * plan.knot_dt {
            return None;
        }
        let e = ((since / plan.knot_dt) as usize).min(EXTENSION_KNOTS - 1);
        let (q, v) = split_x(&tr.forward_extension[e]);
        Some((q, v, tr.knot_index as usize))
    }

    /// The next future event whose post-event mode is the robot's: its backward extension.
    fn early(&self, plan: &Trajectory, knots: &[Knot], t_rel: f64, m_est: u8, k: usize) -> Option<(QSdk, VSdk, usize)> {
        let tr = plan.transitions().iter().filter(|tr| tr.time_s > t_rel && tr.knot_index as usize >= k).find(|tr| tr.mask_after == m_est)?;
        let until = tr.time_s - t_rel;
        let e = ((until / plan.knot_dt) as usize).min(EXTENSION_KNOTS - 1);
        let (q, v) = split_x(&tr.backward_extension[e]);
        let first = (tr.knot_index as usize + 1).min(knots.len() - 1);
        Some((q, v, first))
    }
}
