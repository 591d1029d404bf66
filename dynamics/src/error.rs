//! Typed errors: bad input is reported, never a panic.

use thiserror::Error;

/// Errors while building a [`crate::Model`] from a URDF.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The URDF text did not parse.
    #[error("URDF parse error: {0}")]
    Parse(String),
    /// The URDF has no link that is nobody's child, or several.
    #[error("URDF must have exactly one root link, found {0}")]
    RootLinks(usize),
    /// A joint type other than fixed, revolute or continuous.
    #[error("joint `{name}` has unsupported type {kind} (only fixed, revolute, continuous)")]
    UnsupportedJoint {
        /// Joint name.
        name: String,
        /// Its URDF type.
        kind: String,
    },
    /// A joint refers to a link that does not exist, or a link is reached twice.
    #[error("URDF tree is inconsistent at `{0}`")]
    Tree(String),
    /// A revolute joint with a zero axis.
    #[error("joint `{0}` has a zero axis")]
    ZeroAxis(String),
    /// A requested foot link is not in the URDF.
    #[error("foot link `{0}` not found")]
    MissingFoot(String),
    /// A joint the motor map needs is not in the model.
    #[error("joint `{0}` not found in the model")]
    MissingJoint(String),
}

/// Errors of the algorithms (wrong sizes, degenerate contact sets).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DynamicsError {
    /// An input vector or slice has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Length the model needs.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The base quaternion has (near) zero norm.
    #[error("base quaternion has zero norm")]
    ZeroQuaternion,
    /// The stance set names a foot the model does not have.
    #[error("stance set {0:#b} names a foot beyond the model's feet")]
    BadStance(u32),
    /// The contact Delassus matrix `J M⁻¹ Jᵀ` is not positive definite (redundant contacts).
    #[error("contact constraints are singular (J M^-1 J^T not positive definite)")]
    SingularContact,
    /// The `Data` was built for a model of another size.
    #[error("Data was built for another model (bodies, nv or feet differ)")]
    DataMismatch,
    /// The mass matrix was not positive definite (should never happen with positive inertias).
    #[error("mass matrix not positive definite")]
    SingularMassMatrix,
    /// A saltation matrix was asked at a state where the guard is not crossed transversally
    /// (touchdown: the foot does not approach the ground; liftoff: the normal force does not
    /// decrease), so `D_x g · f⁻` is not negative and eq. 1 is undefined.
    #[error("event is not transversal (guard rate D_x g · f- is not negative)")]
    NonTransversalEvent,
    /// A touchdown was asked for a foot already in the stance set, or a liftoff for one not in it.
    #[error("foot {0} cannot make this transition from the given stance set")]
    BadTransition(usize),
    /// A body index beyond the model's bodies.
    #[error("body {0} is not a body of the model")]
    BadBody(usize),
}

/// Checks a length.
#[inline(always)]
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), DynamicsError> {
    if expected == got {
        Ok(())
    } else {
        Err(DynamicsError::Dimension {
            what,
            expected,
            got,
        })
    }
}
