//! `sim_bridge`: the process that plays the A1 on the bus, in place of the hardware bridge
//! (`hal`), for CI and experiments. It runs a [`sim::ScenarioRunner`] and
//!
//! - subscribes `LowCmd` (SDK motor order; NaN/negative gains rejected by `msgs::Validate`,
//!   gains/torques beyond the wire range and unknown motor modes by the board rules of
//!   [`convert::motor_command`]; every rejection counted in `LoopStats.invalid_inputs`);
//! - publishes `LowState` at 1 kHz (500 Hz selectable), `GroundTruth` (the true state in the
//!   `EstimatedState` layout), `ScenarioEvent`s (start, push, motor block, end) and `LoopStats`
//!   (`state_code` = [`bridge::DriveState`]);
//! - keeps one of two clocks ([`config::ClockMode`]): real time, or lock-step (one tick per
//!   answering LowCmd), optionally gated on the planner (`--wait-for-trajectory`, [`gate`]: every
//!   `gate-ms` the simulation holds until a final plan has answered the state);
//! - damps the joints when commands stop, like the A1's motor boards: in real time after
//!   `command-timeout-ms` (50) without a valid LowCmd; in lock-step when the wall-clock liveness
//!   watchdog (`liveness-timeout-ms`, 200) fires, after which the simulation advances in real
//!   time with damping. LowState reports `motor_mode = MODE_DAMPING` on every motor while damped.
//!
//! # Command line and configuration
//! ```text
//! sim_bridge [--prefix P] [--config bridge.toml] [--print-config]
//!            [--scenario sim_bridge/scenarios/push_lateral_1p0.toml] [--clock real-time|lock-step] [--rate-hz 1000|500]
//! ```
//! The config file (all keys optional, kebab-case) holds [`config::BridgeConfig`]; flags
//! override it. Scenario files: see `sim::scenario`; the shipped ones are in
//! `sim_bridge/scenarios/` (stand, lateral pushes of 0.5 / 1.0 / 1.5 m/s, a 150 ms motor block).
//! On exit it prints one line `HILQR_SUMMARY {json}` ([`run::RunSummary`]).
//!
//! `sim_commander` (a bin of this package) is a minimal controller for tests and demos: it
//! answers every LowState with a PD stand command.
//!
//! # Example (no IPC)
//! ```
//! use std::time::Instant;
//! use sim_bridge::{bridge::{Bridge, DriveState}, config::BridgeConfig};
//! let mut b = Bridge::new(&BridgeConfig::default(), &sim::Scenario::default()).unwrap();
//! b.tick(true).unwrap(); // no command yet: damped
//! assert_eq!((b.robot_time_ns(), b.drive()), (1_000_000, DriveState::Damping));
//! let mut cmd = msgs::LowCmd::default();
//! for (i, m) in cmd.motors.iter_mut().enumerate() {
//!     (m.q, m.kp, m.kd, m.motor_mode) = (robot::STAND_POSE[i], 60.0, 5.0, robot::wire::MODE_SERVO);
//! }
//! b.offer(&cmd, Instant::now()).unwrap();
//! for _ in 0..500 {
//!     b.tick(false).unwrap();
//! }
//! // Standing: the accelerometer reads +g along z and the feet carry the weight.
//! assert!((b.sensors().accelerometer[2] - 9.81).abs() < 0.5);
//! assert!((b.sensors().foot_force.iter().sum::<f64>() - 12.777 * 9.81).abs() < 10.0);
//! ```
#![warn(missing_docs)]

pub mod bridge;
pub mod config;
pub mod convert;
pub mod gate;
pub mod judge;
pub mod pacer;
pub mod run;

use std::path::Path;

/// Reads and checks a scenario file.
pub fn load_scenario(path: &Path) -> Result<sim::Scenario, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read scenario {}: {e}", path.display()))?;
    sim::Scenario::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))
}
