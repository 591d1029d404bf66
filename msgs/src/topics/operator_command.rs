//! `OperatorCommand`: what a person (or the launcher) asks of the stack.

use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;
use crate::validate::{check_header, ValidationError, Validate};

/// Operator requests. An e-stop is latched by the bridge until an explicit `Reset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum OperatorMode {
    /// Damp every joint (kp = 0, kd > 0, no torque).
    Damp = 1,
    /// Stand at the current position and hold it.
    Stand = 2,
    /// Track the planner's trajectories.
    Track = 3,
    /// Emergency stop: damping, latched in the bridge.
    EStop = 4,
    /// Clear a latched e-stop or power-protect trip (the robot then damps until told otherwise).
    Reset = 5,
}

impl OperatorMode {
    /// Decode a code.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Self::Damp),
            2 => Some(Self::Stand),
            3 => Some(Self::Track),
            4 => Some(Self::EStop),
            5 => Some(Self::Reset),
            _ => None,
        }
    }
}

/// One operator command.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hilqr::OperatorCommand")]
pub struct OperatorCommand {
    /// Common header.
    pub header: Header,
    /// [`OperatorMode`] code.
    pub mode: u8,
    /// Explicit padding, zero.
    pub _pad: [u8; 7],
}

impl OperatorCommand {
    /// The decoded mode, if known.
    pub fn mode(&self) -> Option<OperatorMode> {
        OperatorMode::from_code(self.mode)
    }
}

impl Validate for OperatorCommand {
    fn validate(&self) -> Result<(), ValidationError> {
        check_header(&self.header)?;
        if self.mode().is_none() {
            return Err(ValidationError::UnknownCode { field: "mode".into(), code: self.mode as u32 });
        }
        Ok(())
    }
}
