//! Checking a received payload before anything uses it.
//!
//! Every topic implements [`Validate`]; the subscriber helpers call it on every sample, so a NaN,
//! a denormalised quaternion or an out-of-range count is rejected at the boundary (and counted)
//! instead of reaching a controller. The error names the offending field.

use crate::header::{Header, SCHEMA_VERSION};

/// Tolerance on |‖q‖ − 1| for every quaternion on every topic.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Why a payload was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    /// The header's schema version is not [`SCHEMA_VERSION`].
    #[error("schema version {found}, expected {expected}")]
    SchemaVersion {
        /// Version in the sample.
        found: u32,
        /// Version this build understands.
        expected: u32,
    },
    /// A floating-point field is NaN or infinite.
    #[error("field `{field}` is not finite")]
    NotFinite {
        /// Path of the field, e.g. `motors[3].q`.
        field: String,
    },
    /// A quaternion's norm is off by more than [`QUATERNION_NORM_TOLERANCE`].
    #[error("quaternion `{field}` has norm {norm}")]
    QuaternionNorm {
        /// Path of the field.
        field: String,
        /// Its norm.
        norm: f64,
    },
    /// A count or index is out of its range.
    #[error("field `{field}` = {value} is out of range (max {max})")]
    OutOfRange {
        /// Path of the field.
        field: String,
        /// Value found.
        value: u64,
        /// Largest allowed value.
        max: u64,
    },
    /// Two fields that must differ are equal (a transition that changes no contact).
    #[error("field `{field}` must differ from `{other}`")]
    Unchanged {
        /// Path of the field.
        field: String,
        /// Path of the field it must differ from.
        other: String,
    },
    /// A field that must be non-negative (a gain, a duration) is negative.
    #[error("field `{field}` is negative")]
    Negative {
        /// Path of the field.
        field: String,
    },
    /// A real-valued field (a duration, a time) is above its largest allowed value.
    #[error("field `{field}` = {value} is above its limit {max}")]
    AboveLimit {
        /// Path of the field.
        field: String,
        /// Value found.
        value: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An enumerated field holds an unknown code.
    #[error("field `{field}` holds unknown code {code}")]
    UnknownCode {
        /// Path of the field.
        field: String,
        /// Code found.
        code: u32,
    },
}

/// A payload that can check itself.
pub trait Validate {
    /// `Ok(())` if every field is usable, otherwise the first problem found.
    fn validate(&self) -> Result<(), ValidationError>;
}

pub(crate) fn check_header(h: &Header) -> Result<(), ValidationError> {
    if h.schema_version != SCHEMA_VERSION {
        return Err(ValidationError::SchemaVersion { found: h.schema_version, expected: SCHEMA_VERSION });
    }
    Ok(())
}

/// Fails with [`ValidationError::NotFinite`] naming `field[i]` for the first non-finite entry.
// Field names are built lazily (closures): validation runs on every received sample, and a
// Trajectory has hundreds of fields, so formatting names eagerly would allocate on the hot path.

/// Fails with [`ValidationError::NotFinite`] naming `field[i]` for the first non-finite entry.
pub(crate) fn check_finite(field: impl FnOnce() -> String, values: &[f64]) -> Result<(), ValidationError> {
    // Sum of products is finite iff every entry is (NaN/inf propagate); one pass, no branches.
    if values.iter().fold(0.0, |acc, v| acc + v * 0.0).is_finite() {
        return Ok(());
    }
    let i = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
    let field = field();
    Err(ValidationError::NotFinite { field: if values.len() == 1 { field } else { format!("{field}[{i}]") } })
}

pub(crate) fn check_quaternion(field: impl Fn() -> String, q: &[f64; 4]) -> Result<(), ValidationError> {
    check_finite(&field, q)?;
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(ValidationError::QuaternionNorm { field: field(), norm });
    }
    Ok(())
}

pub(crate) fn check_at_most(field: impl FnOnce() -> String, value: f64, max: f64) -> Result<(), ValidationError> {
    if value > max {
        return Err(ValidationError::AboveLimit { field: field(), value, max });
    }
    Ok(())
}

pub(crate) fn check_range(field: impl FnOnce() -> String, value: u64, max: u64) -> Result<(), ValidationError> {
    if value > max {
        return Err(ValidationError::OutOfRange { field: field(), value, max });
    }
    Ok(())
}
