//! `LoopStats`: health of one process's loop, published by every process about once a second.

use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;
use crate::validate::{check_finite, check_header, ValidationError, Validate};

/// Length of [`LoopStats::process_name`].
pub const PROCESS_NAME_LEN: usize = 32;

/// Period and input statistics of a process's loop since the previous `LoopStats`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::LoopStats")]
pub struct LoopStats {
    /// Common header.
    pub header: Header,
    /// Process name, UTF-8, zero-padded.
    pub process_name: [u8; PROCESS_NAME_LEN],
    /// Loop iterations in this window.
    pub iterations: u64,
    /// Nominal period, µs (0 for event-driven loops).
    pub period_us: f64,
    /// Median wake lateness, µs: how much later than it should have the loop woke up — after its
    /// timer's deadline (hal, real-time sim_bridge), or after its input was published (the input's
    /// header stamp: estimator, tracker). Never a compute time. 0 when no iteration of the window
    /// had a due time (a lock-step sim_bridge waiting for answers).
    pub jitter_p50_us: f64,
    /// 99th percentile of the same, µs.
    pub jitter_p99_us: f64,
    /// Largest in the window, µs.
    pub jitter_max_us: f64,
    /// Iterations that overran their deadline in this window: woke more than a period late
    /// (timer loops), or took longer than the process's compute deadline from wake-up to output
    /// (estimator 500 µs, tracker `deadline-us`).
    pub deadline_misses: u64,
    /// Samples lost on inputs (sequence gaps) in this window.
    pub dropped_inputs: u64,
    /// Samples rejected by `validate()` in this window.
    pub invalid_inputs: u64,
    /// Process-specific state code (e.g. tracker: 0 damping, 1 stand, 2 track).
    pub state_code: u32,
    /// Explicit padding, zero.
    pub _pad: u32,
}

impl LoopStats {
    /// Set the process name (truncated to [`PROCESS_NAME_LEN`] bytes).
    pub fn set_process_name(&mut self, name: &str) {
        self.process_name = [0; PROCESS_NAME_LEN];
        let n = name.len().min(PROCESS_NAME_LEN);
        self.process_name[..n].copy_from_slice(&name.as_bytes()[..n]);
    }

    /// The process name as a string (lossy).
    pub fn process_name(&self) -> String {
        let end = self.process_name.iter().position(|&b| b == 0).unwrap_or(PROCESS_NAME_LEN);
        String::from_utf8_lossy(&self.process_name[..end]).into_owned()
    }
}

impl Validate for LoopStats {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        check_finite(|| "period_us".into(), &[self.period_us])?;
        check_finite(|| "jitter_p50_us".into(), &[self.jitter_p50_us])?;
        check_finite(|| "jitter_p99_us".into(), &[self.jitter_p99_us])?;
        check_finite(|| "jitter_max_us".into(), &[self.jitter_max_us])?;
        Ok(())
    }
}
