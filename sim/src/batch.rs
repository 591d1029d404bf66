//! Batch rollouts: B closed-loop policies from one start state, in parallel on a rayon pool
//! passed in, bit-identical to a sequential run (the planner's parallel line search).
//!
//! A rollout has `knots` knots of `knot_dt` seconds, each simulated in `substeps` steps of
//! `knot_dt / substeps` on the nominal plant (no delay, no noise). At every substep the policy
//! maps (rollout index, knot, substep, state, contact mask) to a [`MotorCommand`] — pure
//! torques (kp = kd = 0) or PD targets with gains, applied by the same implicit motor model as
//! the plant. Each rollout owns a [`Simulator`] and a [`Rollout`] buffer, both sized once, so
//! which thread runs it cannot change its result: parallel equals sequential bit for bit.
//!
//! Per knot k the buffer holds the state x_k (k = 0..=knots, x_0 the start), the contact mask
//! at x_k, and the mean contact force over knot interval k (k < knots); plus the contact events
//! (touchdown/liftoff of a foot, with the substep and the states x⁻ before and x⁺ after it),
//! which the backward pass needs for its saltation matrices. States are in the `dynamics`
//! layout (joints in model order; [`SimState::joint_positions`] gives SDK order). The rollouts
//! step the same [`Simulator`] as the plant, body collision points included: a rollout that falls
//! lands on its trunk and knees as the plant would.
//!
//! For the HiLQR line search (`hilqr::rollout::BatchRollout`), an adapter uses one
//! [`RolloutWorkspace`] as each slot's workspace: its `rollout` calls [`RolloutWorkspace::run`]
//! with a closure that evaluates the `LinearPolicy` (torques, kp = kd = 0) and then copies the
//! knots (mode = contact mask), the mean forces (12 per knot) and the events (merged per step by
//! `mask_before → mask_after`, with `substep` and x⁻/x⁺) into the slot's buffer.

use std::ops::ControlFlow;
use std::sync::Arc;

use dynamics::Model;
use nalgebra::{SVector, Vector3};
use rayon::prelude::*;
use robot::{NQ, NUM_LEGS, NUM_MOTORS, NV};

use crate::command::MotorCommand;
use crate::params::SimParams;
use crate::simulator::{SimError, Simulator};
use crate::state::SimState;

/// Shape of a rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSpec {
    /// Knots (intervals) per rollout.
    pub knots: usize,
    /// Length of one knot interval, s.
    pub knot_dt: f64,
    /// Simulator steps per knot (step = knot_dt / substeps).
    pub substeps: usize,
}

/// What the policy sees at a substep.
#[derive(Debug, Clone, Copy)]
pub struct PolicyInput<'a> {
    /// Index of the rollout in the batch (e.g. selects the line-search step size α).
    pub rollout: usize,
    /// Knot the substep belongs to.
    pub knot: usize,
    /// Substep within the rollout (0 .. knots·substeps).
    pub substep: usize,
    /// The current state.
    pub state: &'a SimState,
    /// Feet in contact at this state (bit i = SDK leg i).
    pub contact_mask: u8,
    /// At the first substep of knot k ≥ 1, the mean contact force of each foot over knot k − 1
    /// (world, N): what a caller scoring the rollout knot by knot needs before it goes on.
    pub previous_knot_force: Option<&'a [Vector3<f64>; NUM_LEGS]>,
}

/// A closed-loop policy. Implemented for every `Fn(&PolicyInput, &mut MotorCommand) + Sync`;
/// `command` arrives zeroed ([`MotorCommand::ZERO`]) at every call.
pub trait RolloutPolicy: Sync {
    /// Writes the command for this substep.
    fn command(&self, input: &PolicyInput<'_>, command: &mut MotorCommand);
}

impl<F: Fn(&PolicyInput<'_>, &mut MotorCommand) + Sync> RolloutPolicy for F {
    fn command(&self, input: &PolicyInput<'_>, command: &mut MotorCommand) {
        self(input, command)
    }
}

/// Touchdown or liftoff.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactEventKind {
    /// The foot's mask bit went 0 → 1.
    Touchdown,
    /// The foot's mask bit went 1 → 0.
    Liftoff,
}

/// A contact change inside a rollout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Substep (0-based) whose step changed the mask.
    pub substep: usize,
    /// Knot that substep belongs to.
    pub knot: usize,
    /// SDK leg index.
    pub foot: usize,
    /// What happened.
    pub kind: ContactEventKind,
    /// Contact mask before the step (feet changing in one step share it: an engine whose modes
    /// are whole masks merges them into one transition `mask_before → mask_after`).
    pub mask_before: u8,
    /// Contact mask after the step.
    pub mask_after: u8,
    /// q, v before the step.
    pub q_minus: SVector<f64, NQ>,
    /// See `q_minus`.
    pub v_minus: SVector<f64, NV>,
    /// q, v after the step.
    pub q_plus: SVector<f64, NQ>,
    /// See `q_plus`.
    pub v_plus: SVector<f64, NV>,
}

/// Why a rollout stopped early (the remaining knots repeat the last valid state).
#[derive(Debug, Clone, PartialEq)]
pub enum RolloutFault {
    /// A step was quarantined (non-finite or runaway state) at this substep.
    Quarantined {
        /// Substep of the fault.
        substep: usize,
    },
    /// The policy asked to stop before this substep ([`RolloutWorkspace::run_until`]).
    Stopped {
        /// The first substep not simulated.
        substep: usize,
    },
}

/// One rollout's results, preallocated for the spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Configuration at each knot (knots + 1 entries, model joint order).
    pub q: Vec<SVector<f64, NQ>>,
    /// Velocity at each knot (knots + 1).
    pub v: Vec<SVector<f64, NV>>,
    /// Contact mask at each knot (knots + 1).
    pub contact_mask: Vec<u8>,
    /// Mean contact force per foot over each knot interval (knots), world frame, N.
    pub mean_contact_force: Vec<[Vector3<f64>; NUM_LEGS]>,
    /// Torque each motor applied over each substep (knots × substeps, SDK motor order), N·m:
    /// what the boards' PD and the envelope made of the command, so that a caller can replay
    /// the rollout as pure torque or as feedforward around it.
    pub applied_torque: Vec<[f64; NUM_MOTORS]>,
    /// Contact events in order (at most the capacity given at construction).
    pub events: Vec<ContactEvent>,
    /// Events that did not fit into `events`.
    pub dropped_events: usize,
    /// Substeps in which some motor command was invalid (and drove nothing).
    pub invalid_command_steps: usize,
    /// Set if the rollout stopped early.
    pub fault: Option<RolloutFault>,
}

impl Rollout {
    fn new(spec: &RolloutSpec, max_events: usize) -> Self {
        Self {
            q: vec![SVector::zeros(); spec.knots + 1],
            v: vec![SVector::zeros(); spec.knots + 1],
            contact_mask: vec![0; spec.knots + 1],
            mean_contact_force: vec![[Vector3::zeros(); NUM_LEGS]; spec.knots],
            applied_torque: vec![[0.0; NUM_MOTORS]; spec.knots * spec.substeps],
            events: Vec::with_capacity(max_events),
            dropped_events: 0,
            invalid_command_steps: 0,
            fault: None,
        }
    }
}

/// Everything one rollout needs: its own simulator (scratch), working states and output
/// buffer, all sized once. [`BatchRollout`] holds one per rollout; an adapter to another
/// rollout interface (the HiLQR line search's `BatchRollout` trait) can use one per slot as its
/// workspace and call [`RolloutWorkspace::run`] with a per-rollout `FnMut` policy.
#[derive(Debug, Clone)]
pub struct RolloutWorkspace {
    spec: RolloutSpec,
    sim: Simulator,
    state: SimState,
    before: SimState,
    out: Rollout,
}

/// Preallocated batch of rollouts.
#[derive(Debug, Clone)]
pub struct BatchRollout {
    spec: RolloutSpec,
    slots: Vec<RolloutWorkspace>,
}

impl BatchRollout {
    /// `capacity` rollouts of shape `spec` on `model` with `params` (its `dt` is replaced by
    /// `knot_dt / substeps`), each keeping up to `max_events` contact events.
    pub fn new(model: Arc<Model>, params: &SimParams, spec: RolloutSpec, capacity: usize, max_events: usize) -> Result<Self, SimError> {
        let slot = RolloutWorkspace::new(model, params, spec, max_events)?;
        // One constructor call per slot: a cloned Vec would not keep the events' capacity.
        let slots = (0..capacity).map(|_| slot.fresh_clone(max_events)).collect();
        Ok(Self { spec, slots })
    }

    /// The spec.
    pub fn spec(&self) -> &RolloutSpec {
        &self.spec
    }

    /// How many rollouts fit.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Result of rollout `b` of the last run.
    pub fn rollout(&self, b: usize) -> &Rollout {
        &self.slots[b].out
    }

    /// Runs rollouts `0..count` from `start` in parallel on `pool`.
    pub fn run<P: RolloutPolicy>(&mut self, pool: &rayon::ThreadPool, start: &SimState, count: usize, policy: &P) -> Result<(), SimError> {
        self.check(start, count)?;
        let spec = self.spec;
        pool.install(|| {
            self.slots[..count].par_iter_mut().enumerate().for_each(|(b, slot)| {
                slot.run_unchecked(&spec, b, start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| {
                    policy.command(i, c);
                    ControlFlow::Continue(())
                });
            });
        });
        Ok(())
    }

    /// Runs rollouts `0..count` from `start` one after the other on the calling thread.
    pub fn run_sequential<P: RolloutPolicy>(&mut self, start: &SimState, count: usize, policy: &P) -> Result<(), SimError> {
        self.check(start, count)?;
        let spec = self.spec;
        for (b, slot) in self.slots[..count].iter_mut().enumerate() {
            slot.run_unchecked(&spec, b, start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| {
                policy.command(i, c);
                ControlFlow::Continue(())
            });
        }
        Ok(())
    }

    fn check(&self, start: &SimState, count: usize) -> Result<(), SimError> {
        if count > self.slots.len() {
            return Err(SimError::InvalidState("more rollouts than the batch's capacity"));
        }
        if !start.is_valid() {
            return Err(SimError::InvalidState("start state has wrong sizes or non-finite entries"));
        }
        Ok(())
    }
}

impl RolloutWorkspace {
    /// A workspace for rollouts of `spec` on `model` with `params` (its `dt` is replaced by
    /// `knot_dt / substeps`), keeping up to `max_events` contact events.
    pub fn new(model: Arc<Model>, params: &SimParams, spec: RolloutSpec, max_events: usize) -> Result<Self, SimError> {
        if spec.knots == 0 || spec.substeps == 0 || spec.knot_dt.is_nan() || spec.knot_dt <= 0.0 {
            return Err(SimError::InvalidState("rollout spec needs knots ≥ 1, substeps ≥ 1, knot_dt > 0"));
        }
        let mut p = *params;
        p.dt = spec.knot_dt / spec.substeps as f64;
        let sim = Simulator::new(model, p)?;
        let zero = SimState::at_rest(dynamics::neutral(sim.model()));
        Ok(Self { spec, sim, state: zero.clone(), before: zero, out: Rollout::new(&spec, max_events) })
    }

    fn fresh_clone(&self, max_events: usize) -> Self {
        Self { spec: self.spec, sim: self.sim.clone(), state: self.state.clone(), before: self.before.clone(), out: Rollout::new(&self.spec, max_events) }
    }

    /// The spec.
    pub fn spec(&self) -> &RolloutSpec {
        &self.spec
    }

    /// Changes the knot interval (the step becomes `knot_dt / substeps`), for an interface that
    /// gives the interval per call rather than at construction.
    pub fn set_knot_dt(&mut self, knot_dt: f64) -> Result<(), SimError> {
        self.sim.set_dt(knot_dt / self.spec.substeps as f64)?;
        self.spec.knot_dt = knot_dt;
        Ok(())
    }

    /// The output of the last run.
    pub fn output(&self) -> &Rollout {
        &self.out
    }

    /// Rolls out `policy` from `start` (`rollout` is passed to the policy as its index). The
    /// start state's `contact_mask`, `impulse` and `body_impulse` (the contact warm start) are
    /// used as given: a state from a step or [`Simulator::stand_state`] has them; for a state
    /// from an estimator set the mask with [`Simulator::touching_mask`]. Allocates nothing.
    pub fn run<P: FnMut(&PolicyInput<'_>, &mut MotorCommand)>(&mut self, rollout: usize, start: &SimState, policy: &mut P) -> Result<&Rollout, SimError> {
        self.run_until(rollout, start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| {
            policy(i, c);
            ControlFlow::Continue(())
        })
    }

    /// [`RolloutWorkspace::run`] with a policy that may end the rollout: when it returns
    /// `Break` at a substep, that substep and the rest are not simulated, the output's `fault` is
    /// [`RolloutFault::Stopped`] and the remaining knots repeat the last state. A line search
    /// stops a candidate this way once its cost can no longer be accepted.
    pub fn run_until<P: FnMut(&PolicyInput<'_>, &mut MotorCommand) -> ControlFlow<()>>(
        &mut self,
        rollout: usize,
        start: &SimState,
        policy: &mut P,
    ) -> Result<&Rollout, SimError> {
        if !start.is_valid() {
            return Err(SimError::InvalidState("start state has wrong sizes or non-finite entries"));
        }
        let spec = self.spec;
        self.run_unchecked(&spec, rollout, start, policy);
        Ok(&self.out)
    }

    fn run_unchecked<P: FnMut(&PolicyInput<'_>, &mut MotorCommand) -> ControlFlow<()>>(
        &mut self,
        spec: &RolloutSpec,
        b: usize,
        start: &SimState,
        policy: &mut P,
    ) {
        let out = &mut self.out;
        out.events.clear();
        out.dropped_events = 0;
        out.invalid_command_steps = 0;
        out.fault = None;
        self.state.copy_from(start);
        store_knot(out, 0, &self.state);
        let inv = 1.0 / spec.substeps as f64;
        let mut command;
        for knot in 0..spec.knots {
            let mut force_sum = [Vector3::zeros(); NUM_LEGS];
            for sub in 0..spec.substeps {
                let substep = knot * spec.substeps + sub;
                if out.fault.is_none() {
                    command = MotorCommand::ZERO;
                    let previous_knot_force = (sub == 0 && knot > 0).then(|| &out.mean_contact_force[knot - 1]);
                    let input = PolicyInput { rollout: b, knot, substep, state: &self.state, contact_mask: self.state.contact_mask, previous_knot_force };
                    if policy(&input, &mut command).is_break() {
                        out.fault = Some(RolloutFault::Stopped { substep });
                        continue;
                    }
                    self.before.copy_from(&self.state);
                    // The state was checked at the start and the simulator never stores an
                    // invalid one, so the step cannot fail; treat a failure as a fault anyway.
                    let report = match self.sim.step(&mut self.state, &command) {
                        Ok(r) => r,
                        Err(_) => {
                            out.fault = Some(RolloutFault::Quarantined { substep });
                            continue;
                        }
                    };
                    if report.fault.is_some() {
                        out.fault = Some(RolloutFault::Quarantined { substep });
                    }
                    if report.invalid_command_mask != 0 {
                        out.invalid_command_steps += 1;
                    }
                    out.applied_torque[substep] = report.applied_torque;
                    for (s, f) in force_sum.iter_mut().zip(report.contact_force.iter()) {
                        *s += f;
                    }
                    let changed = self.before.contact_mask ^ self.state.contact_mask;
                    for foot in 0..NUM_LEGS {
                        if changed >> foot & 1 == 0 {
                            continue;
                        }
                        let kind = if self.state.contact_mask >> foot & 1 == 1 { ContactEventKind::Touchdown } else { ContactEventKind::Liftoff };
                        if out.events.len() < out.events.capacity() {
                            out.events.push(ContactEvent {
                                substep,
                                knot,
                                foot,
                                kind,
                                mask_before: self.before.contact_mask,
                                mask_after: self.state.contact_mask,
                                q_minus: SVector::from_column_slice(self.before.q.as_slice()),
                                v_minus: SVector::from_column_slice(self.before.v.as_slice()),
                                q_plus: SVector::from_column_slice(self.state.q.as_slice()),
                                v_plus: SVector::from_column_slice(self.state.v.as_slice()),
                            });
                        } else {
                            out.dropped_events += 1;
                        }
                    }
                }
            }
            for f in force_sum.iter_mut() {
                *f *= inv;
            }
            out.mean_contact_force[knot] = force_sum;
            store_knot(out, knot + 1, &self.state);
        }
    }
}

fn store_knot(out: &mut Rollout, k: usize, s: &SimState) {
    out.q[k].copy_from_slice(s.q.as_slice());
    out.v[k].copy_from_slice(s.v.as_slice());
    out.contact_mask[k] = s.contact_mask;
}
