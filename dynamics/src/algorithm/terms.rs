//! Everything a time-stepping simulator needs at one state, in one call (Pinocchio's
//! `computeAllTerms` for this model): M and its factor, the bias b, and the foot kinematics.

use super::cholesky::cholesky;
use super::crba::crba;
use super::feet::foot_kinematics;
use super::rnea::nonlinear_effects_at_placements;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::DVector;

/// At `(q, v)` (lengths nq, nv) fills `data.crba.mass_matrix` (M, armature included),
/// `data.crba.ltdl` (its factor, for [`crate::mass_solve_in_place`]), `data.rnea.nle`
/// (b = C v + g) and `data.feet.{position, velocity, jacobian, drift}` (world frame).
pub fn all_terms<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<(), DynamicsError> {
    crba(model, data, q)?;
    cholesky(model, data)?;
    nonlinear_effects_at_placements(model, data, v)?;
    foot_kinematics(model, data, q, v)
}
