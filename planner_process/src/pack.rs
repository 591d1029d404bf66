//! A HiLQR iterate as a `Trajectory` message (the topic layout, the SDK chart).
//!
//! Knot k of the message is knot k of the iterate: q, v = x_k, u = u_k, the feedback gain that
//! tracks the iterate at k (`gains.K[gain_knot(k)]`: for an improved iterate the knot whose
//! gains its own rollout applied, `rollout.gain_knots[k]`, since its gains come from the pass
//! along the previous iterate; after a backward pass at the iterate, k itself —
//! `Solver::tracking_gain_knot` says which), the rollout's mean contact forces over the knot
//! and the mode at the knot's start. Every event of the iterate becomes a transition record
//! with the masks before and after it and its reference extensions (III-D), computed with the
//! solver's own extension rule: the pre-event segment flowed forward in its mode with its last
//! input held, one state per knot after the event (`forward_extension[i]` is the state at knot
//! e + 1 + i, e the event's knot), and the post-event segment flowed backward from x⁺
//! (`backward_extension[i]` at knot e − i). Where the horizon ends first the last state is
//! repeated.
//!
//! Nothing here allocates once the packer is built, except the extension caches the first time
//! an iterate has more events than any before it.

use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::rollout::RolloutBuffer;
use hilqr::solver::{Extensions, Gains, ReferenceSource};
use hilqr::{HybridSystem, IntegratorSettings};
use msgs::{Trajectory, TransitionRecord, EXTENSION_KNOTS, MAX_KNOTS, MAX_TRANSITIONS};
use planner::{A1Data, A1};
use robot::{NDX, NQ, NUM_LEGS, NUM_MOTORS, NX};

/// The header fields of a plan that do not come from the iterate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanMeta {
    /// Plan id (never 0).
    pub trajectory_id: u64,
    /// Robot time of knot 0, ns (the estimate's).
    pub t0_robot_ns: u64,
    /// `header.seq` of the estimate solved from.
    pub estimated_state_seq: u64,
    /// Iteration that produced the iterate (0: the warm start).
    pub iteration: u32,
    /// The solve converged.
    pub converged: bool,
    /// The last plan of its solve.
    pub final_plan: bool,
    /// Monotonic start of the solve, ns.
    pub solve_start_ns: u64,
    /// Solve start to this plan, ns.
    pub solve_duration_ns: u64,
}

/// Why an iterate could not be packed (the planner then publishes nothing for it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackError {
    /// More knots than the message holds.
    #[error("horizon of {0} knots exceeds the message's {MAX_KNOTS}")]
    Horizon(usize),
    /// A non-finite number (the message would be rejected by every subscriber).
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
}

/// Packs iterates of one problem shape; owns what the extension flows need.
pub struct PlanPacker {
    a1: A1,
    data: A1Data,
    integrator: IntegratorSettings,
    extensions: Extensions<StanceSet, NX>,
    /// Transition records left out because the message holds [`MAX_TRANSITIONS`] (counted).
    pub dropped_transitions: u64,
}

fn to_sdk(a1: &A1, x: &State) -> [f64; NX] {
    let (q, v) = a1.chart().state_from_model(x);
    let mut out = [0.0; NX];
    out[..NQ].copy_from_slice(&q);
    out[NQ..].copy_from_slice(&v);
    out
}

impl PlanPacker {
    /// A packer for horizons of up to `horizon` knots; `integrator` must be the solver's (the
    /// extensions are flowed as the solver flows them).
    pub fn new(a1: &A1, integrator: IntegratorSettings, horizon: usize, max_segments: usize) -> Self {
        Self { a1: a1.clone(), data: a1.create_data(), integrator, extensions: Extensions::new(max_segments, horizon), dropped_transitions: 0 }
    }

    /// Writes the iterate into `out` (every field but the header, which the publisher stamps).
    pub fn pack(
        &mut self,
        out: &mut Trajectory,
        traj: &hilqr::Trajectory<StanceSet, NX, NUM_MOTORS>,
        gains: &Gains<NDX, NUM_MOTORS>,
        rollout: &RolloutBuffer<StanceSet, NX, NUM_MOTORS>,
        gain_knot: &dyn Fn(usize) -> usize,
        meta: &PlanMeta,
    ) -> Result<(), PackError> {
        let n = traj.horizon();
        if n == 0 || n > MAX_KNOTS {
            return Err(PackError::Horizon(n));
        }
        out.trajectory_id = meta.trajectory_id;
        out.t0_robot_ns = meta.t0_robot_ns;
        out.knot_dt = traj.dt;
        out.knot_count = n as u32;
        out.planner_iteration = meta.iteration;
        out.converged = meta.converged as u8;
        out.final_plan = meta.final_plan as u8;
        out.solve_start_ns = meta.solve_start_ns;
        out.solve_duration_ns = meta.solve_duration_ns;
        out.estimated_state_seq = meta.estimated_state_seq;
        out.cost = traj.cost;
        let chart = self.a1.chart();
        for k in 0..n {
            let kn = &mut out.knots[k];
            let (q, v) = chart.state_from_model(&traj.xs[k]);
            kn.q = q;
            kn.v = v;
            kn.u = chart.input_from_model(&traj.us[k]);
            let g = gain_knot(k).min(n - 1);
            chart.gain_from_model(&gains.K[g], &mut kn.k);
            let f = rollout.contact_force(k);
            for leg in 0..NUM_LEGS {
                kn.grf[leg] = if f.len() >= 3 * NUM_LEGS { [f[3 * leg], f[3 * leg + 1], f[3 * leg + 2]] } else { [0.0; 3] };
            }
            kn.contact_mask = traj.modes[k].0 as u8;
            kn._pad = [0; 7];
        }
        self.pack_transitions(out, traj);
        let finite = |xs: &[f64]| xs.iter().all(|v| v.is_finite());
        if !finite(&[out.cost]) {
            return Err(PackError::NonFinite("cost"));
        }
        for kn in out.knots() {
            if !(finite(&kn.q) && finite(&kn.v) && finite(&kn.u)) {
                return Err(PackError::NonFinite("knot state or input"));
            }
            if !finite(&kn.k) {
                return Err(PackError::NonFinite("knot gain"));
            }
            if !kn.grf.iter().all(|f| finite(f)) {
                return Err(PackError::NonFinite("knot contact force"));
            }
        }
        for tr in out.transitions() {
            let ext = tr.forward_extension.iter().chain(tr.backward_extension.iter()).all(|x| finite(x));
            if !(finite(&tr.x_minus) && finite(&tr.x_plus) && ext && tr.time_s.is_finite()) {
                return Err(PackError::NonFinite("transition record"));
            }
        }
        Ok(())
    }

    fn pack_transitions(&mut self, out: &mut Trajectory, traj: &hilqr::Trajectory<StanceSet, NX, NUM_MOTORS>) {
        out.transition_count = 0;
        // Segment i ends at event i and segment i + 1 starts there. Without the segments (more
        // events than reserved) the records carry no extensions beyond x⁻ / x⁺ themselves.
        let segmented = self.extensions.rebuild(traj);
        let (a1, data, integ) = (&self.a1, &mut self.data, &self.integrator);
        for (i, (e_knot, ev)) in traj.all_events().enumerate() {
            if i >= MAX_TRANSITIONS {
                self.dropped_transitions += 1;
                continue;
            }
            let tr: &mut TransitionRecord = &mut out.transitions[i];
            tr.knot_index = e_knot as u32;
            tr.mask_before = ev.from.0 as u8;
            tr.mask_after = ev.to.0 as u8;
            tr._pad = [0; 2];
            tr.time_s = ev.t - traj.t0;
            tr.x_minus = to_sdk(a1, &ev.x_minus);
            tr.x_plus = to_sdk(a1, &ev.x_plus);
            let have = segmented && i + 1 < self.extensions.segments.len();
            let mut last = tr.x_minus;
            for m in 0..EXTENSION_KNOTS {
                if have {
                    let k = e_knot + 1 + m;
                    last = to_sdk(a1, &self.extensions.state(a1, data, integ, traj, ReferenceSource::Forward(i), k));
                }
                tr.forward_extension[m] = last;
            }
            let mut last = tr.x_plus;
            for m in 0..EXTENSION_KNOTS {
                if have && m <= e_knot {
                    last = to_sdk(a1, &self.extensions.state(a1, data, integ, traj, ReferenceSource::Backward(i + 1), e_knot - m));
                }
                tr.backward_extension[m] = last;
            }
            out.transition_count += 1;
        }
    }
}
