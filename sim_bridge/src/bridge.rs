//! The bridge without IPC: which command drives the robot (the last valid one, or damping when
//! commands stop), and ticks of the scenario. The loops in [`crate::run`] feed it from the bus;
//! tests drive it directly.

use std::time::{Duration, Instant};

use msgs::LowCmd;
use sim::scenario::FiredEvent;
use sim::{MotorCommand, Scenario, ScenarioRunner, SensorReading, SimError, SimState};

use crate::config::BridgeConfig;
use crate::convert::{motor_command, CommandRejection};

/// Most scenario events one published tick can carry.
pub const MAX_TICK_EVENTS: usize = 16;

/// What drove the robot in the last tick (LoopStats `state_code`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum DriveState {
    /// A valid, fresh LowCmd.
    Commanded = 0,
    /// No valid LowCmd for too long: the joints are damped.
    Damping = 1,
    /// The scenario blocks the motors.
    Blocked = 2,
    /// The scenario has ended.
    Ended = 3,
}

/// Why the bridge could not start.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// Bad scenario.
    #[error(transparent)]
    Scenario(#[from] sim::ScenarioError),
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The model did not load.
    #[error("model: {0}")]
    Model(String),
}

/// Scenario runner plus command bookkeeping.
pub struct Bridge {
    runner: ScenarioRunner,
    steps_per_tick: usize,
    damping_kd: f64,
    command: MotorCommand,
    /// Motor mode of each motor in the current command (reported back in LowState).
    modes: [u8; robot::NUM_MOTORS],
    damping: MotorCommand,
    last_valid: Option<Instant>,
    last_valid_robot_time_ns: Option<u64>,
    /// (`plan_t0_robot_ns`, `plan_final`) of the last valid command.
    last_valid_plan: (u64, bool),
    rejected: u64,
    accepted: u64,
    events: [Option<(u64, FiredEvent)>; MAX_TICK_EVENTS],
    event_count: usize,
    drive: DriveState,
    foot_radius: f64,
    /// Body points (trunk, hips, thighs, knees) that carried load in any step of the last tick.
    body_contact_mask: u32,
}

impl Bridge {
    /// Builds the plant of `scenario` and checks `config` against it.
    pub fn new(config: &BridgeConfig, scenario: &Scenario) -> Result<Self, BridgeError> {
        config.validate(scenario.plant.dt)?;
        let model = dynamics::Model::a1().map_err(|e| BridgeError::Model(e.to_string()))?;
        let runner = ScenarioRunner::new(&model, scenario)?;
        Ok(Self {
            runner,
            steps_per_tick: config.steps_per_tick(scenario.plant.dt),
            damping_kd: config.damping_kd,
            command: MotorCommand::damping(config.damping_kd),
            modes: [robot::wire::MODE_DAMPING; robot::NUM_MOTORS],
            damping: MotorCommand::damping(config.damping_kd),
            last_valid: None,
            last_valid_robot_time_ns: None,
            last_valid_plan: (0, false),
            rejected: 0,
            accepted: 0,
            events: [None; MAX_TICK_EVENTS],
            event_count: 0,
            drive: DriveState::Damping,
            foot_radius: robot::FOOT_RADIUS,
            body_contact_mask: 0,
        })
    }

    /// Takes a LowCmd that passed `Validate`: applies the board's semantics and, if the board
    /// would accept it, makes it the current command (received at wall time `now`).
    pub fn offer(&mut self, cmd: &LowCmd, now: Instant) -> Result<(), CommandRejection> {
        match motor_command(cmd, self.damping_kd) {
            Ok(c) => {
                self.command = c;
                for (m, c) in self.modes.iter_mut().zip(cmd.motors.iter()) {
                    *m = c.motor_mode;
                }
                self.last_valid = Some(now);
                self.last_valid_robot_time_ns = Some(cmd.robot_time_ns);
                self.last_valid_plan = (cmd.plan_t0_robot_ns, cmd.plan_final == 1);
                self.accepted += 1;
                Ok(())
            }
            Err(e) => {
                self.rejected += 1;
                Err(e)
            }
        }
    }

    /// Whether no valid command arrived within `timeout` before `now` (or none ever did).
    pub fn commands_stale(&self, now: Instant, timeout: Duration) -> bool {
        self.last_valid.is_none_or(|t| now.saturating_duration_since(t) > timeout)
    }

    /// Robot time the last valid command answered, ns.
    pub fn last_answered_ns(&self) -> Option<u64> {
        self.last_valid_robot_time_ns
    }

    /// The plan the last valid command followed: its start (robot time, ns) and whether it is
    /// a final plan.
    pub fn last_plan(&self) -> (u64, bool) {
        self.last_valid_plan
    }

    /// Commands refused by [`Self::offer`] since the start.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Commands accepted since the start.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// One published tick: `steps_per_tick` simulator steps under the current command, or under
    /// damping if `damp`.
    pub fn tick(&mut self, damp: bool) -> Result<(), SimError> {
        self.event_count = 0;
        let cmd = if damp { self.damping } else { self.command };
        let mut blocked = false;
        self.body_contact_mask = 0;
        for _ in 0..self.steps_per_tick {
            let out = self.runner.tick(&cmd)?;
            blocked |= out.blocked;
            let t = out.robot_time_ns;
            for e in out.fired() {
                if self.event_count < MAX_TICK_EVENTS {
                    self.events[self.event_count] = Some((t, e));
                    self.event_count += 1;
                }
            }
            // Over every step of the tick: an impact shorter than a tick still counts.
            self.body_contact_mask |= self.runner.last_report().body_contact_mask;
        }
        self.drive = if self.runner.ended().is_some() {
            DriveState::Ended
        } else if blocked {
            DriveState::Blocked
        } else if damp {
            DriveState::Damping
        } else {
            DriveState::Commanded
        };
        Ok(())
    }

    /// Body points (bit i = `sim::contact::body` point i: trunk corners, hips, thigh shoulders,
    /// knees) whose normal force exceeded the contact threshold in any step of the last tick.
    pub fn body_contact_mask(&self) -> u32 {
        self.body_contact_mask
    }

    /// Scenario events of the last tick with their robot times.
    pub fn events(&self) -> impl Iterator<Item = (u64, FiredEvent)> + '_ {
        self.events[..self.event_count].iter().flatten().copied()
    }

    /// Motor mode to report per motor after a tick with `damp` (damping mode while damped).
    pub fn motor_modes(&self, damp: bool) -> [u8; robot::NUM_MOTORS] {
        if damp {
            [robot::wire::MODE_DAMPING; robot::NUM_MOTORS]
        } else {
            self.modes
        }
    }

    /// What drove the robot in the last tick.
    pub fn drive(&self) -> DriveState {
        self.drive
    }

    /// Sensor readings after the last tick.
    pub fn sensors(&self) -> &SensorReading {
        // The runner keeps the last tick's output; `tick` has run at least once before use.
        &self.last_output().sensors
    }

    fn last_output(&self) -> &sim::TickOutput {
        self.runner.last_output()
    }

    /// Robot time, ns.
    pub fn robot_time_ns(&self) -> u64 {
        self.runner.time_ns()
    }

    /// The true state.
    pub fn state(&self) -> &SimState {
        self.runner.state()
    }

    /// `Some(success)` once the scenario has ended.
    pub fn ended(&self) -> Option<bool> {
        self.runner.ended()
    }

    /// The scenario runner (simulator, model).
    pub fn runner(&mut self) -> &mut ScenarioRunner {
        &mut self.runner
    }

    /// Foot sphere radius, m.
    pub fn foot_radius(&self) -> f64 {
        self.foot_radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stand_cmd() -> LowCmd {
        let mut c = LowCmd::default();
        for (i, m) in c.motors.iter_mut().enumerate() {
            m.q = robot::STAND_POSE[i];
            m.kp = robot::STANCE_KP[i % 3];
            m.kd = robot::STANCE_KD[i % 3];
            m.motor_mode = robot::wire::MODE_SERVO;
        }
        c
    }

    #[test]
    fn commands_go_stale_after_the_timeout_and_a_bad_one_does_not_refresh_them() {
        let mut b = Bridge::new(&BridgeConfig::default(), &Scenario::default()).unwrap();
        let t0 = Instant::now();
        let timeout = Duration::from_millis(50);
        assert!(b.commands_stale(t0, timeout), "no command yet: damping");
        b.offer(&stand_cmd(), t0).unwrap();
        assert!(!b.commands_stale(t0 + Duration::from_millis(49), timeout));
        let mut bad = stand_cmd();
        bad.motors[0].kp = 1e5;
        assert!(b.offer(&bad, t0 + Duration::from_millis(30)).is_err());
        assert!(b.commands_stale(t0 + Duration::from_millis(51), timeout), "only valid commands count");
        assert_eq!((b.accepted(), b.rejected()), (1, 1));
    }

    #[test]
    fn a_limp_robot_collapses_onto_its_body_and_the_tick_reports_it() {
        let mut b = Bridge::new(&BridgeConfig::default(), &Scenario::default()).unwrap();
        let mut limp = stand_cmd();
        for m in limp.motors.iter_mut() {
            (m.kp, m.kd) = (0.0, 0.0);
        }
        b.offer(&limp, Instant::now()).unwrap();
        let mut first = None;
        for k in 0..1500 {
            b.tick(false).unwrap();
            if first.is_none() && b.body_contact_mask() != 0 {
                first = Some(k);
            }
        }
        assert!(first.is_some(), "the collapse must land on the body");
        assert_ne!(b.body_contact_mask(), 0, "and rest there");
        assert!(b.state().q[2] > 0.0, "the base stays above the floor: {}", b.state().q[2]);
    }

    #[test]
    fn at_500_hz_a_tick_is_two_physics_steps() {
        let cfg = BridgeConfig { rate_hz: 500.0, ..BridgeConfig::default() };
        let mut b = Bridge::new(&cfg, &Scenario::default()).unwrap();
        b.offer(&stand_cmd(), Instant::now()).unwrap();
        b.tick(false).unwrap();
        assert_eq!(b.robot_time_ns(), 2_000_000);
        assert_eq!(b.drive(), DriveState::Commanded);
        assert!(b.events().any(|(_, e)| e == FiredEvent::Start));
        let bad = BridgeConfig { rate_hz: 300.0, ..BridgeConfig::default() };
        assert!(Bridge::new(&bad, &Scenario::default()).is_err());
    }
}
