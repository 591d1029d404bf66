//! The topic types. Each is `#[repr(C)]`, fixed-size, heap-free, `ZeroCopySend` with a pinned type
//! name, and [`Plain`]: no padding, every bit pattern valid, so in particular valid as all zeros (a
//! shared-memory slot can be zeroed and filled in place, and a recording's bytes decoded back).
//! [`layout`] checks this for every topic at compile time. Each topic lives on its own service,
//! named by [`Topic::SERVICE`].

mod estimated_state;
pub mod layout;
mod loop_stats;
mod low_cmd;
mod low_state;
mod operator_command;
mod scenario_event;
mod trajectory;

pub use estimated_state::*;
pub use loop_stats::*;
pub use low_cmd::*;
pub use low_state::*;
pub use operator_command::*;
pub use scenario_event::*;
pub use trajectory::*;

use crate::header::Header;
use crate::validate::Validate;
use iceoryx2::prelude::ZeroCopySend;
pub use layout::Plain;

/// A payload type with its service and the QoS every process uses for it.
///
/// Every process opens a topic through [`crate::service::Bus`], which reads these constants, so
/// the QoS is identical everywhere (iceoryx2 refuses to open a service with incompatible QoS).
///
/// # Safety
///
/// `unsafe` code relies on every topic being a `#[repr(C)]` struct that is [`Plain`] (no padding,
/// every bit pattern valid, hence valid as all zeros — `publish_with` zeroes a shared-memory slot
/// and borrows it as `&mut Self`; `record` reads samples as bytes and bytes back as samples), and
/// on [`Topic::header`] / [`Topic::header_mut`] returning the header stored in the value itself.
/// The `Plain` bound is checked by the compiler ([`layout`]: fields in declaration order without
/// gaps, which is the `#[repr(C)]` layout); the header accessors are the implementor's promise.
/// Only this module implements `Topic`.
pub unsafe trait Topic: Plain + ZeroCopySend + core::fmt::Debug + Copy + Validate + 'static {
    /// Service name under the stack's prefix.
    const SERVICE: &'static str;
    /// Maximum simultaneous publishers. `LowState` has 1, so a simulated and a real bridge can
    /// never drive the same prefix.
    const MAX_PUBLISHERS: usize;
    /// Largest buffer a subscriber may ask for.
    const SUBSCRIBER_MAX_BUFFER: usize;
    /// Samples a late subscriber receives on connecting (the latest one).
    const HISTORY: usize = 1;
    /// The common header.
    fn header(&self) -> &Header;
    /// The common header, mutable.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! topic {
    ($ty:ty, $service:literal, $max_pub:expr, $max_buf:expr) => {
        // SAFETY: `#[repr(C)]`, `Plain` (checked in `layout`), header accessors return the field.
        unsafe impl Topic for $ty {
            const SERVICE: &'static str = $service;
            const MAX_PUBLISHERS: usize = $max_pub;
            const SUBSCRIBER_MAX_BUFFER: usize = $max_buf;
            fn header(&self) -> &Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    };
}

// The 1 kHz topics allow 256-sample buffers so a recorder can absorb a compression stall of a
// quarter second (a lock-step simulator may run several times faster than real time).
topic!(LowState, "hilqr/low_state", 1, 256);
topic!(LowCmd, "hilqr/low_cmd", 2, 256);
topic!(EstimatedState, "hilqr/estimated_state", 2, 256);
topic!(Trajectory, "hilqr/trajectory", 2, 8);
topic!(LoopStats, "hilqr/loop_stats", 16, 64);
topic!(ScenarioEvent, "hilqr/scenario_event", 2, 64);
topic!(OperatorCommand, "hilqr/operator_command", 4, 16);

// SAFETY: `#[repr(C)]`, `Plain` (checked in `layout`), the header is the inner state's.
unsafe impl Topic for GroundTruth {
    const SERVICE: &'static str = "hilqr/ground_truth";
    const MAX_PUBLISHERS: usize = 1;
    const SUBSCRIBER_MAX_BUFFER: usize = 256;
    fn header(&self) -> &Header {
        &self.state.header
    }
    fn header_mut(&mut self) -> &mut Header {
        &mut self.state.header
    }
}
