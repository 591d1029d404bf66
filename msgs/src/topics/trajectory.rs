//! `Trajectory`: the planner's latest plan with its feedback gains (planner → tracker).
//!
//! About 310 KB: never build one on the stack. Publish it through
//! [`crate::service::TopicPublisher::publish_with`], which hands out the shared-memory slot zeroed.

use iceoryx2::prelude::ZeroCopySend;
use robot::{NDX, NQ, NUM_LEGS, NUM_MOTORS, NV, NX};

use crate::header::Header;
use crate::validate::{check_at_most, check_finite, check_header, check_quaternion, check_range, ValidationError, Validate};

/// Maximum number of knots in one trajectory.
pub const MAX_KNOTS: usize = 64;
/// Maximum number of hybrid transitions recorded in one trajectory.
pub const MAX_TRANSITIONS: usize = 16;
/// Knots of state in each extension of a transition record.
pub const EXTENSION_KNOTS: usize = 5;
/// Entries of one gain matrix: `NUM_MOTORS` rows × `NDX` columns, row-major.
pub const GAIN_LEN: usize = NUM_MOTORS * NDX;

/// Longest knot a plan may have, s (a 64-knot plan then spans at most 64 s; real plans use
/// 1-50 ms knots). Bounds the arithmetic on plan times.
pub const MAX_KNOT_DT_S: f64 = 1.0;
/// Latest robot time a plan may start at, ns (2⁶² ns ≈ 146 years): leaves room for any horizon
/// and timeout added to it without overflow.
pub const MAX_T0_ROBOT_NS: u64 = 1 << 62;

/// One knot of the plan, valid from `t0 + k·dt` to `t0 + (k+1)·dt` (zero-order hold of `u` and `k`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::Knot")]
pub struct Knot {
    /// Configuration: [p (world), quaternion (x, y, z, w), 12 joints in SDK order].
    pub q: [f64; NQ],
    /// Velocity: [base linear (base frame), base angular (base frame), 12 joint rates].
    pub v: [f64; NV],
    /// Joint torques, N·m, SDK order.
    pub u: [f64; NUM_MOTORS],
    /// Feedback gain K, row-major 12 × 36: `k[i * NDX + j]` maps tangent coordinate j of
    /// x ⊖ x_ref (see the crate docs for the chart) to motor i's torque.
    pub k: [f64; GAIN_LEN],
    /// Planned ground reaction force per foot, world frame, N.
    pub grf: [[f64; 3]; NUM_LEGS],
    /// Planned contact mask (bit i: leg i in stance).
    pub contact_mask: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

impl Default for Knot {
    fn default() -> Self {
        let mut q = [0.0; NQ];
        q[6] = 1.0;
        Self { q, v: [0.0; NV], u: [0.0; NUM_MOTORS], k: [0.0; GAIN_LEN], grf: [[0.0; 3]; NUM_LEGS], contact_mask: 0, _pad: [0; 7] }
    }
}

impl Knot {
    /// Gain entry K[row, col] (row: motor in SDK order, col: tangent coordinate).
    pub fn gain(&self, row: usize, col: usize) -> f64 {
        self.k[row * NDX + col]
    }
}

/// One hybrid transition of the plan, with the reference extensions (paper III-D) the tracker
/// follows on a mode mismatch without integrating dynamics.
///
/// A state here is x = [q (19), v (18)] in the knot layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::TransitionRecord")]
pub struct TransitionRecord {
    /// The event happens inside knot `knot_index` (between its start and the next knot).
    pub knot_index: u32,
    /// Contact mask just before the event (bit i: leg i in stance). Several events in one knot
    /// each carry their own pair, so the second one's "before" is the first one's "after".
    pub mask_before: u8,
    /// Contact mask just after the event; differs from `mask_before` (touchdowns set bits,
    /// liftoffs clear them, one event may do both).
    pub mask_after: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 2],
    /// Time of the event after `t0_robot_ns`, s.
    pub time_s: f64,
    /// State just before the event.
    pub x_minus: [f64; NX],
    /// State just after the event (reset applied).
    pub x_plus: [f64; NX],
    /// The pre-event mode flowed forward past the event with the pre-event input held, one state
    /// per knot dt after `x_minus` (for a late event: the robot is still in the old mode).
    pub forward_extension: [[f64; NX]; EXTENSION_KNOTS],
    /// The post-event mode flowed backward from `x_plus`, one state per knot dt before the event
    /// (for an early event: the robot is already in the new mode).
    pub backward_extension: [[f64; NX]; EXTENSION_KNOTS],
}

impl TransitionRecord {
    /// Legs that touch down in this event.
    pub fn touchdowns(&self) -> u8 {
        self.mask_after & !self.mask_before
    }
    /// Legs that lift off in this event.
    pub fn liftoffs(&self) -> u8 {
        self.mask_before & !self.mask_after
    }
}

impl Default for TransitionRecord {
    fn default() -> Self {
        Self {
            knot_index: 0,
            mask_before: 0,
            mask_after: 0,
            _pad: [0; 2],
            time_s: 0.0,
            x_minus: [0.0; NX],
            x_plus: [0.0; NX],
            forward_extension: [[0.0; NX]; EXTENSION_KNOTS],
            backward_extension: [[0.0; NX]; EXTENSION_KNOTS],
        }
    }
}

/// A plan: knots with gains and the transitions between hybrid segments.
///
/// The tracker applies, in knot k (zero-order hold), **u = u_k + K_k · (x ⊖ x_k)**.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("hilqr::Trajectory")]
pub struct Trajectory {
    /// Common header.
    pub header: Header,
    /// Identifies this plan (the planner increments it per published plan; 0 is never used).
    pub trajectory_id: u64,
    /// Robot time of knot 0, ns.
    pub t0_robot_ns: u64,
    /// Knot duration, s.
    pub knot_dt: f64,
    /// Number of valid knots, 1..=[`MAX_KNOTS`].
    pub knot_count: u32,
    /// Number of valid transition records, 0..=[`MAX_TRANSITIONS`].
    pub transition_count: u32,
    /// Planner iteration that produced this plan.
    pub planner_iteration: u32,
    /// 1 if the solve converged, 0 if it ended on its budget or iteration cap.
    pub converged: u8,
    /// 1: the last plan of its solve (the planner moves on to a newer state); 0: an intermediate
    /// iterate, published as soon as it improved the cost. The lock-step gate waits for a final
    /// plan; a tracker follows either.
    pub final_plan: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 2],
    /// `CLOCK_MONOTONIC` time the solve started, ns.
    pub solve_start_ns: u64,
    /// Wall time from the solve's start to this plan, ns.
    pub solve_duration_ns: u64,
    /// `header.seq` of the `EstimatedState` the solve started from.
    pub estimated_state_seq: u64,
    /// Cost of the plan.
    pub cost: f64,
    /// Knots; only the first `knot_count` are valid.
    pub knots: [Knot; MAX_KNOTS],
    /// Transitions; only the first `transition_count` are valid.
    pub transitions: [TransitionRecord; MAX_TRANSITIONS],
}

impl Trajectory {
    /// The valid knots.
    pub fn knots(&self) -> &[Knot] {
        &self.knots[..(self.knot_count as usize).min(MAX_KNOTS)]
    }

    /// The valid transition records.
    pub fn transitions(&self) -> &[TransitionRecord] {
        &self.transitions[..(self.transition_count as usize).min(MAX_TRANSITIONS)]
    }

    /// Robot time at which the plan runs out, ns. Saturates at `u64::MAX` (a validated plan is far
    /// from it: `t0_robot_ns` ≤ [`MAX_T0_ROBOT_NS`], horizon ≤ `MAX_KNOTS` × [`MAX_KNOT_DT_S`]).
    pub fn end_robot_ns(&self) -> u64 {
        // f64 → u64 casts saturate (NaN → 0), so only the addition needs care.
        let horizon_ns = (self.knot_count as f64 * self.knot_dt * 1e9) as u64;
        self.t0_robot_ns.saturating_add(horizon_ns)
    }

    /// Knot that is active at robot time `t_ns`, or `None` before `t0` or after the last knot.
    pub fn knot_at(&self, t_ns: u64) -> Option<usize> {
        if t_ns < self.t0_robot_ns || self.knot_dt <= 0.0 {
            return None;
        }
        let k = ((t_ns - self.t0_robot_ns) as f64 * 1e-9 / self.knot_dt).floor() as usize;
        (k < self.knot_count as usize).then_some(k)
    }
}

impl Validate for Trajectory {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        check_range(|| "knot_count".into(), self.knot_count as u64, MAX_KNOTS as u64)?;
        if self.knot_count == 0 {
            return Err(ValidationError::OutOfRange { field: "knot_count".into(), value: 0, max: MAX_KNOTS as u64 });
        }
        check_range(|| "transition_count".into(), self.transition_count as u64, MAX_TRANSITIONS as u64)?;
        check_finite(|| "knot_dt".into(), &[self.knot_dt])?;
        if self.knot_dt <= 0.0 {
            return Err(ValidationError::Negative { field: "knot_dt".into() });
        }
        check_at_most(|| "knot_dt".into(), self.knot_dt, MAX_KNOT_DT_S)?;
        check_range(|| "t0_robot_ns".into(), self.t0_robot_ns, MAX_T0_ROBOT_NS)?;
        check_finite(|| "cost".into(), &[self.cost])?;
        for (i, kn) in self.knots().iter().enumerate() {
            check_finite(|| format!("knots[{i}].q"), &kn.q)?;
            let quat: [f64; 4] = kn.q[3..7].try_into().expect("4 entries");
            check_quaternion(|| format!("knots[{i}].q[3..7]"), &quat)?;
            check_finite(|| format!("knots[{i}].v"), &kn.v)?;
            check_finite(|| format!("knots[{i}].u"), &kn.u)?;
            check_finite(|| format!("knots[{i}].k"), &kn.k)?;
            for (f, grf) in kn.grf.iter().enumerate() {
                check_finite(|| format!("knots[{i}].grf[{f}]"), grf)?;
            }
            check_range(|| format!("knots[{i}].contact_mask"), kn.contact_mask as u64, 0b1111)?;
        }
        for (i, tr) in self.transitions().iter().enumerate() {
            check_range(|| format!("transitions[{i}].knot_index"), tr.knot_index as u64, self.knot_count as u64 - 1)?;
            check_range(|| format!("transitions[{i}].mask_before"), tr.mask_before as u64, 0b1111)?;
            check_range(|| format!("transitions[{i}].mask_after"), tr.mask_after as u64, 0b1111)?;
            if tr.mask_before == tr.mask_after {
                return Err(ValidationError::Unchanged { field: format!("transitions[{i}].mask_after"), other: format!("transitions[{i}].mask_before") });
            }
            check_finite(|| format!("transitions[{i}].time_s"), &[tr.time_s])?;
            check_finite(|| format!("transitions[{i}].x_minus"), &tr.x_minus)?;
            check_finite(|| format!("transitions[{i}].x_plus"), &tr.x_plus)?;
            for e in 0..EXTENSION_KNOTS {
                check_finite(|| format!("transitions[{i}].forward_extension[{e}]"), &tr.forward_extension[e])?;
                check_finite(|| format!("transitions[{i}].backward_extension[{e}]"), &tr.backward_extension[e])?;
            }
        }
        Ok(())
    }
}

impl Trajectory {
    /// A zeroed trajectory on the heap (tests and tools; processes write in place in shared memory).
    pub fn new_boxed() -> Box<Trajectory> {
        let b = Box::<Trajectory>::new_zeroed();
        // SAFETY: every field of Trajectory is an integer, float or array of them, so the all-zero
        // bit pattern is a valid value.
        unsafe { b.assume_init() }
    }
}
