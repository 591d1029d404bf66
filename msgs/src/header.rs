//! The header carried by every payload.

use iceoryx2::prelude::ZeroCopySend;

/// Version of the topic layouts. Bump it whenever a `#[repr(C)]` layout in this crate changes; a
/// subscriber rejects samples of another version (see [`crate::Validate`]).
pub const SCHEMA_VERSION: u32 = 2;

/// Common header of every topic.
///
/// `stamp_ns` is `CLOCK_MONOTONIC` of the publishing machine at the moment the payload was
/// complete (just before `send`); robot time, where a topic has one, is a separate field.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[type_name("hilqr::Header")]
pub struct Header {
    /// Must equal [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Explicit padding, always zero.
    pub _reserved: u32,
    /// Per-publisher sequence number, starting at 0 and incremented by one per sample sent.
    pub seq: u64,
    /// `CLOCK_MONOTONIC` time, ns, taken when the payload was written.
    pub stamp_ns: u64,
    /// Identifies one publisher instance (process start); a restarted process gets a new id, so
    /// subscribers can tell a restart (sequence back at 0) from a loss.
    pub publisher_id: u64,
}

/// `CLOCK_MONOTONIC` now, in nanoseconds.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// A publisher id unique to this process start: pid in the high bits, start time in the low bits.
pub fn new_publisher_id() -> u64 {
    let pid = std::process::id() as u64;
    (pid << 40) ^ (monotonic_ns() & 0xFF_FFFF_FFFF)
}
