//! The line search's rollout engine (paper IV-B): `hilqr::BatchRollout` over the time-stepping
//! simulator (`sim::batch`), the role Isaac Gym plays in the paper.
//!
//! Per rollout (one slot, one [`RolloutWorkspace`], so thread placement cannot change a bit):
//! - the start state is x₀ with the solver's mode as its contact mask and no contact warm start;
//! - at **every simulator substep** the candidate's [`LinearPolicy`] is evaluated at the current
//!   state and debounced mask, and applied as the plant gets it: through the tracker's motor
//!   split ([`robot::split::split_joint`]: the gain's diagonal as the boards' PD around the
//!   policy's reference state, the rest feedforward, the net torque clamped to the joint limit);
//! - the **mode** is the contact mask, debounced: a foot's bit follows the simulator's only once
//!   the new value has held for [`SimRolloutSettings::debounce_substeps`] substeps, so a
//!   lightly loaded foot that chatters at the simulator's force threshold makes no events;
//! - every mode change is an event (mask → mask; feet confirmed in one substep share one),
//!   with x⁻ the state before the substep in which the change began and x⁺ the state after
//!   the substep that confirmed it;
//! - the boards' targets are the policy's reference one substep ahead (the board evaluates its
//!   PD at the end of the substep; [`SimRolloutSettings::board_lookahead`]);
//! - per knot: the state, the mode, the input of its first substep (clamped) and the gain knot
//!   used, and the mean contact force of each foot (world, 12 entries); per substep (the
//!   trajectory's trace): the state, the mode and the torque the motors applied;
//! - a simulator fault (quarantine), dropped events or a non-finite input is an error, and the
//!   line search skips that candidate; the simulator stops at the first error, and once a
//!   candidate's cost budget is spent (each step is charged at the next knot's first substep,
//!   when its forces and events are complete).

use crate::system::{Torques, A1};
use dynamics::chart::State;
use dynamics::{Model, StanceSet};
use hilqr::integrator::Event;
use hilqr::rollout::{BatchRollout, LinearPolicy, PolicyQuery, PolicyScratch, RolloutBuffer, RolloutError, RolloutShape, RolloutSpec};
use hilqr::HybridSystem;
use nalgebra::Vector3;
use robot::split::split_joint;
use robot::{NDX, NQ, NUM_LEGS, NUM_MOTORS, NV, NX};
use sim::batch::{PolicyInput, RolloutSpec as SimSpec, RolloutWorkspace};
use sim::command::{MotorCommand, MotorTarget};
use sim::{SimParams, SimState};
use std::ops::ControlFlow;
use std::sync::Arc;

/// Knot interval a workspace starts with; each rollout sets the spec's.
const DEFAULT_KNOT_DT: f64 = 0.01;

/// Settings of the simulator rollouts.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct SimRolloutSettings {
    /// Simulator plant parameters (nominal: no delay, no noise). Its `dt` is replaced by the
    /// knot interval over the solver's `substeps`.
    pub plant: SimParams,
    /// Substeps a foot's new contact state must hold before the mode follows. Default 2 (2 ms at
    /// 1 ms substeps).
    pub debounce_substeps: usize,
    /// Contact events kept per rollout. Default 64.
    pub max_events: usize,
    /// Apply the policy through the motor split (what the plant gets). Default true; false
    /// sends the law's torque as pure feedforward (kp = kd = 0), which is what the backward
    /// pass models — for measuring what the split changes.
    pub motor_split: bool,
    /// Evaluate the policy at every substep (default true, what a 1 kHz tracker does); false
    /// evaluates it at the knot and holds the command over the knot's substeps, which is the
    /// backward pass's model (one input per knot) — for measuring what re-evaluation changes.
    pub policy_every_substep: bool,
    /// Give the boards the policy's reference one substep ahead as their targets (default
    /// true). The simulated board evaluates its PD at the end of the substep, after the joint
    /// has moved: with the sample's reference as target it adds −kp·h·v⁺ − kd·(v⁺ − v) to the
    /// law, which opposes the planned motion and changes with the gain's diagonal, so the
    /// α = 0 rollout with new gains left the iterate. With the next reference the board adds
    /// nothing along the followed trajectory. The tracker sends the same targets.
    pub board_lookahead: bool,
}

impl Default for SimRolloutSettings {
    fn default() -> Self {
        Self { plant: SimParams::default(), debounce_substeps: 2, max_events: 64, motor_split: true, policy_every_substep: true, board_lookahead: true }
    }
}

/// The engine: a model, the A1 system (for the joint map) and the settings.
pub struct SimRollout {
    model: Arc<Model>,
    a1: A1,
    /// Settings.
    pub settings: SimRolloutSettings,
}

impl SimRollout {
    /// An engine on `a1`'s model; checks the plant parameters once.
    pub fn new(a1: &A1, settings: SimRolloutSettings) -> Result<Self, sim::SimError> {
        sim::Simulator::new(Arc::clone(a1.model()), settings.plant)?;
        Ok(Self { model: Arc::clone(a1.model()), a1: a1.clone(), settings })
    }
}

/// Per-slot scratch: the simulator workspace, a start state and the debouncer.
pub struct SimSlot {
    sim: RolloutWorkspace,
    start: SimState,
    knot_dt: f64,
}

fn state_of(s: &SimState) -> State {
    let mut x = State::zeros();
    x.as_mut_slice()[..NQ].copy_from_slice(s.q.as_slice());
    x.as_mut_slice()[NQ..].copy_from_slice(s.v.as_slice());
    x
}

/// What one rollout accumulates substep by substep: the debounced mask (with the pre-change
/// state of each pending foot), the event count, the previous state, and the first failure.
struct Recorder {
    mode: u8,
    pending: [usize; NUM_LEGS],
    x_before: [State; NUM_LEGS],
    sub_before: [usize; NUM_LEGS],
    count: usize,
    prev_x: State,
    failure: Option<RolloutError>,
    debounce: usize,
    substeps: usize,
    t0: f64,
    h: f64,
    dt: f64,
}

impl Recorder {
    /// Feeds the state at the start of `substep` (the end of substep − 1) to the debouncer and
    /// records a confirmed mode change as an event of the step that contains substep − 1.
    fn observe(&mut self, substep: usize, x: &State, raw: u8, out: &mut RolloutBuffer<StanceSet, NX, NUM_MOTORS>) {
        let mut confirmed = 0u8;
        for f in 0..NUM_LEGS {
            if (raw ^ self.mode) >> f & 1 == 1 {
                if self.pending[f] == 0 {
                    self.x_before[f] = self.prev_x;
                    self.sub_before[f] = substep.saturating_sub(1);
                }
                self.pending[f] += 1;
                if self.pending[f] >= self.debounce {
                    confirmed |= 1 << f;
                }
            } else {
                self.pending[f] = 0;
            }
        }
        self.prev_x = *x;
        if confirmed == 0 {
            return;
        }
        let last = substep.saturating_sub(1);
        let (k, j) = (last / self.substeps, last % self.substeps);
        let first = confirmed.trailing_zeros() as usize;
        let tk = self.t0 + k as f64 * self.dt;
        // The raw contact change can precede its knot by up to the debounce; the debounced mask
        // (the mode) changes inside knot k, so the event is timed there (τ ∈ [0, Δ], as hilqr's
        // events are), with x⁻ still the state before the raw change.
        let t = (self.t0 + self.sub_before[first] as f64 * self.h).max(tk);
        let from = StanceSet(self.mode as u32);
        self.mode ^= confirmed;
        let to = StanceSet(self.mode as u32);
        for f in 0..NUM_LEGS {
            if confirmed >> f & 1 == 1 {
                self.pending[f] = 0;
            }
        }
        if out.traj.events[k].len() >= out.traj.events[k].capacity() {
            self.failure.get_or_insert(RolloutError::Engine { knot: k, what: "more contact events in one knot than reserved" });
            return;
        }
        out.push_event(k, j, Event { t, tau: t - tk, x_minus: self.x_before[first], x_plus: *x, from, to, at_start: false });
        self.count += 1;
    }
}

impl BatchRollout<StanceSet, NX, NDX, NUM_MOTORS> for SimRollout {
    type Workspace = SimSlot;

    fn forces_per_knot(&self) -> usize {
        3 * NUM_LEGS
    }

    fn create_workspace(&self, shape: &RolloutShape) -> SimSlot {
        let spec = SimSpec { knots: shape.knots, knot_dt: DEFAULT_KNOT_DT, substeps: shape.substeps.max(1) };
        // The simulator's own event list is not used (the recorder debounces): capacity 0.
        let sim = RolloutWorkspace::new(Arc::clone(&self.model), &self.settings.plant, spec, 0).expect("simulator parameters are checked by SimRollout::new");
        let start = SimState::at_rest(dynamics::neutral(&self.model));
        SimSlot { sim, start, knot_dt: DEFAULT_KNOT_DT }
    }

    fn rollout<S>(
        &self,
        spec: &RolloutSpec<StanceSet, NX>,
        policy: &LinearPolicy<'_, S, NX, NDX, NUM_MOTORS>,
        scratch: &mut PolicyScratch<StanceSet, S::Data, NX>,
        ws: &mut SimSlot,
        out: &mut RolloutBuffer<StanceSet, NX, NUM_MOTORS>,
    ) -> Result<(), RolloutError>
    where
        S: HybridSystem<NX, NDX, NUM_MOTORS, Mode = StanceSet> + Sync,
    {
        policy.begin(scratch);
        let n = out.horizon();
        let m = ws.sim.spec().substeps;
        if m != spec.substeps.max(1) || ws.sim.spec().knots != n {
            return Err(RolloutError::Engine { knot: 0, what: "rollout shape differs from the workspace's" });
        }
        if ws.knot_dt != spec.dt {
            ws.sim.set_knot_dt(spec.dt).map_err(|_| RolloutError::Engine { knot: 0, what: "invalid knot interval" })?;
            ws.knot_dt = spec.dt;
        }
        let h = spec.dt / m as f64;
        out.traj.t0 = spec.t0;
        out.traj.dt = spec.dt;
        ws.start.q.copy_from_slice(&spec.x0.as_slice()[..NQ]);
        ws.start.v.copy_from_slice(&spec.x0.as_slice()[NQ..]);
        ws.start.tick = 0;
        ws.start.contact_mask = (spec.mode0.0 & 0xF) as u8;
        ws.start.impulse = [Vector3::zeros(); NUM_LEGS];
        let x0 = spec.x0;
        let mut rec = Recorder {
            mode: ws.start.contact_mask,
            pending: [0; NUM_LEGS],
            x_before: [x0; NUM_LEGS],
            sub_before: [0; NUM_LEGS],
            count: 0,
            prev_x: x0,
            failure: None,
            debounce: self.settings.debounce_substeps.max(1),
            substeps: m,
            t0: spec.t0,
            h,
            dt: spec.dt,
        };
        let chart = self.a1.chart();
        let split = self.settings.motor_split;
        let every = self.settings.policy_every_substep;
        let lookahead = self.settings.board_lookahead;
        let mut held = MotorCommand::ZERO;
        {
            let out = &mut *out;
            let rec = &mut rec;
            let mut spent = 0.0;
            let mut apply = |input: &PolicyInput<'_>, command: &mut MotorCommand| {
                if rec.failure.is_some() {
                    return ControlFlow::Break(());
                }
                let (k, j) = (input.knot, input.substep % m);
                let x = state_of(input.state);
                if input.substep > 0 {
                    rec.observe(input.substep, &x, input.contact_mask, out);
                }
                // Step k − 1 is complete now (its last substep's events were just confirmed).
                if let (Some(budget), Some(f)) = (&policy.budget, input.previous_knot_force) {
                    let forces: [f64; 3 * NUM_LEGS] = std::array::from_fn(|i| f[i / 3][i % 3]);
                    if let Err(e) = budget.charge(&mut spent, out, k - 1, &forces) {
                        rec.failure = Some(e);
                        return ControlFlow::Break(());
                    }
                }
                let mode = StanceSet(rec.mode as u32);
                if j == 0 {
                    out.begin_knot(k, &x, mode, rec.count);
                }
                if j > 0 && !every {
                    *command = held;
                    return ControlFlow::Continue(());
                }
                let t = spec.t0 + input.substep as f64 * h;
                let q = PolicyQuery { knot: k, substep: j, substeps: m, t, x, mode, transitions: rec.count };
                let p = policy.evaluate(scratch, &q);
                if !p.u.iter().all(|v| v.is_finite()) {
                    rec.failure = Some(RolloutError::NonFiniteInput { knot: k });
                    return ControlFlow::Break(());
                }
                let gain = &policy.gains.K[p.gain_knot];
                let mut applied = Torques::zeros();
                for (motor, target) in command.motors.iter_mut().enumerate() {
                    // Column of the joint in v (6 + model joint); its angle is q[1 + col].
                    let col = chart.v_index(motor);
                    let jm = col - 6;
                    let (q_ref, v_ref) = (p.x_ref[1 + col], p.x_ref[NQ + col]);
                    let board = if lookahead { &p.x_ref_next } else { &p.x_ref };
                    *target = if split {
                        let s = split_joint(p.u[jm], gain[(jm, col)], gain[(jm, NV + col)], x[1 + col] - q_ref, x[NQ + col] - v_ref);
                        MotorTarget { q: board[1 + col], dq: board[NQ + col], tau: s.tau, kp: s.kp, kd: s.kd }
                    } else {
                        MotorTarget { q: q_ref, dq: v_ref, tau: p.u[jm].clamp(-robot::TORQUE_LIMIT, robot::TORQUE_LIMIT), kp: 0.0, kd: 0.0 }
                    };
                    applied[jm] = p.u[jm].clamp(-robot::TORQUE_LIMIT, robot::TORQUE_LIMIT);
                }
                if j == 0 {
                    out.traj.us[k] = applied;
                    out.gain_knots[k] = p.gain_knot;
                    held = *command;
                }
                out.record_substep(k, j, &x, mode, &p.u);
                ControlFlow::Continue(())
            };
            ws.sim.run_until(0, &ws.start, &mut apply).map_err(|_| RolloutError::Engine { knot: 0, what: "invalid start state" })?;
        }
        let sim_out = ws.sim.output();
        let x_end = {
            let mut x = State::zeros();
            x.as_mut_slice()[..NQ].copy_from_slice(sim_out.q[n].as_slice());
            x.as_mut_slice()[NQ..].copy_from_slice(sim_out.v[n].as_slice());
            x
        };
        if rec.failure.is_none() {
            rec.observe(n * m, &x_end, sim_out.contact_mask[n], out);
        }
        if let Some(e) = rec.failure {
            return Err(e);
        }
        // The trace keeps what the motors applied (the boards' PD and the envelope included):
        // the input a follower of this rollout must reproduce, whatever its own gains.
        let trace = &mut out.traj.trace;
        if trace.substeps == m {
            for (u, applied) in trace.us.iter_mut().zip(&sim_out.applied_torque) {
                for (motor, tau) in applied.iter().enumerate() {
                    u[chart.v_index(motor) - 6] = *tau;
                }
            }
        }
        if let Some(sim::batch::RolloutFault::Quarantined { substep }) = sim_out.fault {
            return Err(RolloutError::Engine { knot: substep / m, what: "simulator quarantined a step" });
        }
        for k in 0..n {
            let f = &sim_out.mean_contact_force[k];
            let dst = out.contact_force_mut(k);
            for leg in 0..NUM_LEGS {
                dst[3 * leg..3 * leg + 3].copy_from_slice(f[leg].as_slice());
            }
        }
        out.finish(&x_end, StanceSet(rec.mode as u32), rec.count);
        Ok(())
    }
}
