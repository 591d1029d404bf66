//! Topics, conventions, service set-up and process scaffolding of the hilqr stack.
//!
//! The stack is a chain of OS processes that exchange fixed-size samples through iceoryx2
//! zero-copy shared memory:
//!
//! ```text
//!  hal | sim_bridge ──LowState──▶ estimator ──EstimatedState──▶ planner ──Trajectory──▶ tracker
//!        ▲                                   └────────────EstimatedState───────────────▶   │
//!        └──────────────────────────────────────LowCmd────────────────────────────────────┘
//!  every process ──LoopStats──▶      sim_bridge ──GroundTruth, ScenarioEvent──▶
//!  operator ──OperatorCommand──▶ hal, tracker
//! ```
//!
//! # Conventions (each pinned by a test in [`conventions`])
//!
//! - **Motor order** on every topic is the Unitree SDK's: FR, FL, RR, RL × hip, thigh, calf
//!   (index = 3·leg + joint, [`robot::motor_index`]). Any other order (Pinocchio's alphabetical
//!   FL, FR, RL, RR) exists only inside the `dynamics` crate.
//! - **Quaternions** on every topic are stored as (x, y, z, w) (Pinocchio/Eigen coefficient order),
//!   in fields whose names end in `_xyzw`. The A1's SDK sends (w, x, y, z); the bridge reorders.
//! - **Frames**: world is z-up, gravity (0, 0, −9.81). `EstimatedState` carries the base linear
//!   velocity in the **world** frame and the angular velocity in the **base** frame. The
//!   accelerometer reports specific force in the IMU (= trunk) frame: +9.81 along z at rest.
//! - **Solver state layout** (`Trajectory` knots, [`conventions::layout`]):
//!   q = [p (world), quaternion (x, y, z, w), 12 joints], v = [base linear (base frame), base
//!   angular (base frame), 12 joint rates] — Pinocchio's free-flyer layout, so golden values compare
//!   directly.
//! - **Tangent chart of the gains**: K has 12 rows (motors, SDK order) and 36 columns, row-major.
//!   Its columns act on the tangent vector x ⊖ x_ref = [dq (18), dv (18)], where dq is the
//!   configuration difference of the `dynamics` crate (`difference(q_ref, q)`: Pinocchio's, i.e.
//!   SE(3) log of T_ref⁻¹·T for the base in the base frame, plain differences for the joints), with
//!   the joints in SDK order like every per-motor array (`dynamics` orders them its own way
//!   internally; `dynamics::MotorMap` permutes), and dv = v − v_ref. So x ⊖ x_ref is the tangent vector at x_ref that takes x_ref to x.
//! - **Control law**: u = u_ref + K · (x ⊖ x_ref); so K = −Q_uu⁻¹·Q_ux of the paper (eq. 15)
//!   applies as published.
//! - **Clock**: the bridge (hal or sim_bridge) is the only clock, in `robot_time_ns`. The estimator
//!   wakes on each `LowState`, the tracker on each `EstimatedState`; their own timers only check
//!   liveness. Staleness of control data is judged in robot time; a separate wall-clock watchdog
//!   detects a dead neighbour (this keeps working when a lock-step simulator stops its clock).
//! - **Fixed facts** (limits, armature, wire ranges) come from the `robot` crate, never written twice.
//!
//! # Example
//!
//! ```
//! use msgs::{Bus, LowState, Validate};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let prefix = format!("hqt_doc_{}", std::process::id());
//! let bus = Bus::new(&prefix, "doc")?;
//! let mut publisher = bus.publisher::<LowState>()?;
//! let mut subscriber = bus.subscriber::<LowState>(4)?;
//! publisher.publish_with(|s| {
//!     s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
//!     s.robot_time_ns = 1_000_000;
//! })?;
//! let sample = subscriber.latest()?.expect("one sample");
//! assert_eq!(sample.robot_time_ns, 1_000_000);
//! assert!(sample.validate().is_ok());
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod conventions;
pub mod header;
pub mod process;
pub mod service;
pub mod topics;
pub mod validate;
pub mod wake;

pub use header::{monotonic_ns, Header, SCHEMA_VERSION};
pub use service::{Bus, BusError, Delivery, Received, TopicPublisher, TopicSubscriber, WaitOutcome};
pub use topics::*;
pub use validate::{Validate, ValidationError};
pub use wake::{wait_any, WakeSource};
