//! Time-stepping contact simulator of the Unitree A1: the plant the controllers stabilise and
//! the engine of the planner's parallel rollouts (the two jobs Isaac Gym does in the paper).
//! It knows no IPC; `sim_bridge` puts it on the bus.
//!
//! - [`Simulator`]: fixed step (1 ms default), velocity-level semi-implicit contact with Coulomb
//!   friction ([`contact`]), the A1 motor board's PD + feed-forward law folded implicitly into
//!   the velocity update, torque saturation with a torque–speed envelope ([`MotorParams`]). All
//!   rigid-body math comes from the `dynamics` crate. Deterministic (f64, fixed sweep budget, no
//!   threads inside a step), allocation-free per step, and NaN-safe: an invalid motor command
//!   drives nothing and is reported; a step that would produce a non-finite state is rolled
//!   back and reported ([`StepFault`]).
//! - [`BatchRollout`]: B closed-loop policies from one start state on a rayon pool passed in,
//!   bit-identical to a sequential run.
//! - [`scenario`]: pushes, motor blocks, input delay, sensor noise, randomised plants, scenario
//!   end, from TOML; [`ScenarioRunner`] plays one tick by tick.
//!
//! # Example
//! ```
//! use sim::{MotorCommand, SimParams, Simulator};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut sim = Simulator::a1(SimParams::default())?;
//! // Stand pose, feet on the ground, held by the motors' PD at Unitree's stance gains.
//! let mut state = sim.stand_state(&robot::STAND_POSE, 0.0)?;
//! let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
//! for _ in 0..200 {
//!     let report = sim.step(&mut state, &hold)?;
//!     assert!(report.fault.is_none());
//! }
//! assert_eq!(state.contact_mask, 0b1111); // all four feet carry the robot
//! let total_fz: f64 = sim.last_report().contact_force.iter().map(|f| f.z).sum();
//! assert!((total_fz - 12.777 * 9.81).abs() < 5.0);
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod batch;
pub mod command;
pub mod contact;
pub mod delassus;
pub mod motor;
pub mod params;
pub mod report;
pub mod scenario;
pub mod simulator;
pub mod state;

pub use batch::{BatchRollout, ContactEvent, ContactEventKind, PolicyInput, Rollout, RolloutFault, RolloutPolicy, RolloutSpec, RolloutWorkspace};
pub use command::{MotorCommand, MotorTarget};
pub use params::{ContactParams, MotorParams, ParamError, SimParams};
pub use report::{StepFault, StepReport};
pub use scenario::{Scenario, ScenarioError, ScenarioRunner, SensorReading, TickOutput};
pub use simulator::{SimError, Simulator};
pub use state::SimState;
