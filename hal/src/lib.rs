//! `hal`: the bridge between the hilqr stack and a real Unitree A1, over the A1's low-level UDP
//! protocol (SDK v3.2 / v3.3.x firmware).
//!
//! On the robot, the `hal` process replaces `sim_bridge`: it publishes `msgs::LowState` and
//! consumes `msgs::LowCmd`, and it is the stack's clock. One wrong byte means a robot that does not
//! answer or moves wrongly, so the crate is built in small, separately tested layers:
//!
//! - [`crc`]: Unitree's word CRC (CRC-32/MPEG-2 over byte-reversed words);
//! - [`wire`]: the 610-byte [`wire::LowCmdDatagram`] and the 771-byte [`wire::LowStateDatagram`]
//!   exactly as on the wire (a1.md A.5), which are **not** the SDK's public C structs;
//! - [`mapping`]: datagrams ↔ topics, saturating (never wrapping) values outside the wire's range
//!   and reporting them; the 32-bit µs tick unwrapped into `robot_time_ns`;
//! - [`safety`]: passive start-up, command/state timeouts → damping, joint limits, PowerProtect,
//!   e-stop latches, the shutdown tail — pure functions and one state machine;
//! - [`runtime`]: the 1 kHz / 500 Hz loop of `hal run`; [`tools`]: `hal decode` / `hal encode`;
//! - [`fake_robot`]: the A1's side of the protocol on 127.0.0.1, for tests and benchmarks.
//!
//! ```
//! use hal::wire::{LowCmdDatagram, LowStateDatagram};
//! use hal::mapping::low_cmd_to_datagram;
//!
//! let mut cmd = msgs::LowCmd::default();
//! cmd.motors[0].tau = 200.0; // does not fit the wire's i16 of tau·256
//! let mut d = LowCmdDatagram::passive();
//! let sat = low_cmd_to_datagram(&cmd, &mut d);
//! assert_eq!(sat.tau, 1 << 0); // saturated and reported, not wrapped
//! let bytes = d.to_bytes();
//! assert_eq!(bytes.len(), 610);
//! assert_eq!(LowCmdDatagram::decode(&bytes).unwrap(), d);
//! assert!(LowStateDatagram::decode(&bytes).is_err()); // wrong length, a clear error
//! ```
#![warn(missing_docs)]

pub mod config;
pub mod crc;
pub mod fake_robot;
pub mod mapping;
pub mod runtime;
pub mod safety;
pub mod tools;
pub mod wire;

pub use config::HalConfig;
