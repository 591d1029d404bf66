//! `ScenarioEvent`: what the simulator's scenario does to the robot, and when it ends.

use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;
use crate::validate::{check_finite, check_header, ValidationError, Validate};

/// Kind of a scenario event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum ScenarioEventKind {
    /// The scenario started (robot placed, clock at zero).
    Start = 1,
    /// A base velocity push: `vector` is the velocity change in the world frame, m/s.
    Push = 2,
    /// Motor commands are blocked (the robot gets no torque) for `duration_s`.
    MotorBlock = 3,
    /// The scenario ended; `value` is 1 if the scenario's success criterion held, else 0.
    End = 4,
}

impl ScenarioEventKind {
    /// Decode a code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Self::Start),
            2 => Some(Self::Push),
            3 => Some(Self::MotorBlock),
            4 => Some(Self::End),
            _ => None,
        }
    }
}

/// One scenario event, stamped in robot time.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::ScenarioEvent")]
pub struct ScenarioEvent {
    /// Common header.
    pub header: Header,
    /// Robot time of the event, ns.
    pub robot_time_ns: u64,
    /// Event-specific vector (push: Δv in the world frame, m/s).
    pub vector: [f64; 3],
    /// Event-specific duration, s.
    pub duration_s: f64,
    /// Event-specific scalar.
    pub value: f64,
    /// [`ScenarioEventKind`] code.
    pub kind: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

impl ScenarioEvent {
    /// The decoded kind, if known.
    pub fn kind(&self) -> Option<ScenarioEventKind> {
        ScenarioEventKind::from_code(self.kind)
    }
}

impl Validate for ScenarioEvent {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        check_finite(|| "vector".into(), &self.vector)?;
        check_finite(|| "duration_s".into(), &[self.duration_s])?;
        check_finite(|| "value".into(), &[self.value])?;
        if self.kind().is_none() {
            return Err(ValidationError::UnknownCode { field: "kind".into(), code: self.kind as u32 });
        }
        Ok(())
    }
}
