//! Between the topics (SI units, f64, SDK motor order, quaternion x, y, z, w) and the datagrams
//! (f32, compact i16 counts, quaternion w, x, y, z).
//!
//! Nothing here wraps: a value outside its wire range is saturated to the nearest encodable value
//! and reported in a [`Saturation`] mask, so the caller can count and log it.

mod command;
mod state;
mod tick;

pub use command::{datagram_to_low_cmd, encode_scaled, low_cmd_to_datagram, Clip, Saturation};
pub use state::{datagram_to_low_state, low_state_to_datagram, FootForceCalibration};
pub use tick::{TickStep, TickUnwrapper, MAX_FORWARD_US, RESYNC_AFTER};
