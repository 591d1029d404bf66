//! Plays a [`Scenario`] tick by tick: the plant as the rest of the stack sees it.
//!
//! Per tick (one simulator step): the command enters the input-delay line and the delayed one
//! is applied, unless a motor block is active (then zero torque); pushes due in this tick change
//! the base velocity before the step; after the step the sensors are read (with noise) and the
//! end is judged. Everything random comes from generators seeded by the scenario, so two runs of
//! one scenario with the same commands are bit-identical.

use std::sync::Arc;

use dynamics::Model;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::NUM_MOTORS;

use super::{Scenario, ScenarioError, SensorReading};
use crate::command::MotorCommand;
use crate::report::StepReport;
use crate::simulator::{SimError, Simulator};
use crate::state::SimState;

/// Most events one tick can fire.
pub const MAX_EVENTS_PER_TICK: usize = 8;

/// Something the scenario did in a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FiredEvent {
    /// The scenario started (first tick).
    Start,
    /// The base velocity changed by this (world frame, m/s).
    Push {
        /// Velocity change, m/s.
        delta_v: [f64; 3],
    },
    /// Motors blocked from now for this long, s.
    MotorBlock {
        /// Length, s.
        duration_s: f64,
    },
    /// The scenario ended.
    End {
        /// Whether the success criterion held.
        success: bool,
    },
}

/// Outputs of one tick.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TickOutput {
    /// Robot time after the tick, ns.
    pub robot_time_ns: u64,
    /// Sensor readings (noisy if the scenario says so).
    pub sensors: SensorReading,
    /// Whether the motors were blocked in this tick.
    pub blocked: bool,
    /// Events fired in this tick (first `event_count` entries).
    pub events: [Option<FiredEvent>; MAX_EVENTS_PER_TICK],
    /// Number of events fired.
    pub event_count: usize,
}

impl TickOutput {
    /// The events fired in this tick.
    pub fn fired(&self) -> impl Iterator<Item = FiredEvent> + '_ {
        self.events[..self.event_count].iter().flatten().copied()
    }

    fn fire(&mut self, e: FiredEvent) {
        if self.event_count < MAX_EVENTS_PER_TICK {
            self.events[self.event_count] = Some(e);
            self.event_count += 1;
        }
    }
}

/// A scenario being played.
#[derive(Debug, Clone)]
pub struct ScenarioRunner {
    scenario: Scenario,
    sim: Simulator,
    state: SimState,
    noise_rng: ChaCha8Rng,
    delay_line: Vec<MotorCommand>,
    delay_head: usize,
    delay_primed: bool,
    previous_v_world: Vector3<f64>,
    previous_dq: [f64; NUM_MOTORS],
    ended: Option<bool>,
    friction: f64,
    output: TickOutput,
}

impl ScenarioRunner {
    /// Builds the plant of `scenario` from `model` (randomised if the scenario says so) and
    /// places the robot.
    pub fn new(model: &Model, scenario: &Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let mut plant_rng = ChaCha8Rng::seed_from_u64(scenario.seed ^ 0x005E_ED0F_9AA7);
        let (plant, friction) = match &scenario.randomize {
            Some(r) => r.apply(model, &mut plant_rng),
            None => (model.clone(), scenario.plant.contact.friction),
        };
        let mut params = scenario.plant;
        params.contact.friction = friction;
        let mut sim = Simulator::new(Arc::new(plant), params)?;
        let state = sim.stand_state(&scenario.initial.joints, scenario.initial.height_m)?;
        let delay = scenario.delay_steps();
        let previous_dq = state.joint_velocities(sim.motor_map());
        Ok(Self {
            scenario: scenario.clone(),
            noise_rng: ChaCha8Rng::seed_from_u64(scenario.seed),
            delay_line: vec![MotorCommand::ZERO; delay + 1],
            delay_head: 0,
            delay_primed: false,
            previous_v_world: state.base_velocity_world(),
            previous_dq,
            ended: None,
            friction,
            output: TickOutput::default(),
            sim,
            state,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The true state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// The simulator (model, parameters, last step report).
    pub fn simulator(&mut self) -> &mut Simulator {
        &mut self.sim
    }

    /// The last step's report.
    pub fn last_report(&self) -> &StepReport {
        self.sim.last_report()
    }

    /// The plant's friction coefficient (randomised or as given).
    pub fn friction(&self) -> f64 {
        self.friction
    }

    /// Robot time, s.
    pub fn time_s(&self) -> f64 {
        self.state.tick as f64 * self.sim.params().dt
    }

    /// Robot time, ns.
    pub fn time_ns(&self) -> u64 {
        (self.state.tick as f64 * self.sim.params().dt * 1e9).round() as u64
    }

    /// Foot sphere centres at the current state, world frame, m.
    pub fn foot_positions(&mut self) -> Result<[Vector3<f64>; robot::NUM_LEGS], SimError> {
        self.sim.foot_positions(&self.state)
    }

    /// The output of the last tick.
    pub fn last_output(&self) -> &TickOutput {
        &self.output
    }

    /// `Some(success)` once the scenario has ended.
    pub fn ended(&self) -> Option<bool> {
        self.ended
    }

    /// One tick under `command` (SDK order). Allocates nothing.
    pub fn tick(&mut self, command: &MotorCommand) -> Result<&TickOutput, SimError> {
        let dt = self.sim.params().dt;
        let t0 = self.state.tick as f64 * dt;
        let t1 = t0 + dt;
        self.output.event_count = 0;
        self.output.events = [None; MAX_EVENTS_PER_TICK];
        if self.state.tick == 0 {
            self.output.fire(FiredEvent::Start);
        }
        // Input delay line: the command given now acts `delay` ticks later.
        if !self.delay_primed {
            self.delay_line.fill(*command);
            self.delay_primed = true;
        }
        self.delay_line[self.delay_head] = *command;
        self.delay_head = (self.delay_head + 1) % self.delay_line.len();
        let delayed = self.delay_line[self.delay_head];
        let due = |t: f64| t >= t0 - 0.5 * dt && t < t1 - 0.5 * dt;
        for b in &self.scenario.motor_block {
            if due(b.time_s) {
                self.output.fire(FiredEvent::MotorBlock { duration_s: b.duration_s });
            }
        }
        let blocked = self.scenario.motor_block.iter().any(|b| t0 + 0.5 * dt >= b.time_s && t0 + 0.5 * dt < b.time_s + b.duration_s);
        for i in 0..self.scenario.push.len() {
            let p = self.scenario.push[i];
            if due(p.time_s) {
                let dv = p.delta_v();
                let body = self.state.base_rotation().inverse() * Vector3::new(dv[0], dv[1], dv[2]);
                for a in 0..3 {
                    self.state.v[a] += body[a];
                }
                self.output.fire(FiredEvent::Push { delta_v: dv });
            }
        }
        let applied = if blocked { MotorCommand::ZERO } else { delayed };
        self.sim.step(&mut self.state, &applied)?;
        self.read_sensors(dt);
        self.output.blocked = blocked;
        self.output.robot_time_ns = self.time_ns();
        if self.ended.is_none() {
            if let Some(d) = self.scenario.duration_s {
                if self.time_s() >= d - 0.5 * dt {
                    let success = self.success();
                    self.ended = Some(success);
                    self.output.fire(FiredEvent::End { success });
                }
            }
        }
        Ok(&self.output)
    }

    /// Whether the success criterion holds now: the robot has not fallen by the stack's one
    /// rule ([`robot::fall`]: base height, roll / pitch, trunk-ground contact).
    pub fn success(&self) -> bool {
        let q = &self.state.q;
        let rot = self.state.base_rotation();
        !robot::fall::fell(&[q[0], q[1], q[2]], &[rot.i, rot.j, rot.k, rot.w], self.sim.params().contact.ground_height)
    }

    fn read_sensors(&mut self, dt: f64) {
        let map = *self.sim.motor_map();
        let report = self.sim.last_report();
        let r = &mut self.output.sensors;
        r.joint_q = self.state.joint_positions(&map);
        r.joint_dq = self.state.joint_velocities(&map);
        for i in 0..NUM_MOTORS {
            r.joint_ddq[i] = (r.joint_dq[i] - self.previous_dq[i]) / dt;
        }
        self.previous_dq = r.joint_dq;
        r.tau_est = report.applied_torque;
        let rot = self.state.base_rotation();
        r.quaternion_xyzw = [rot.i, rot.j, rot.k, rot.w];
        r.gyroscope = [self.state.v[3], self.state.v[4], self.state.v[5]];
        // Specific force f = Rᵀ (a − g) with a the base origin's acceleration over the tick
        // (including a push, which a real IMU would feel as a spike).
        let v_world = self.state.base_velocity_world();
        let a = (v_world - self.previous_v_world) / dt;
        self.previous_v_world = v_world;
        let gravity = self.sim.model().gravity;
        let f = rot.inverse() * (a - gravity);
        r.accelerometer = [f.x, f.y, f.z];
        for (ff, cf) in r.foot_force.iter_mut().zip(report.contact_force.iter()) {
            *ff = cf.z;
        }
        self.scenario.noise.apply(r, &mut self.noise_rng);
    }
}
