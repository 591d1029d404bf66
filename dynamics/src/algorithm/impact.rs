//! The plastic impact map for a set of feet.
//!
//! At touchdown q is kept and the velocity jumps so that every foot of the set stops:
//! `Λ = −(J M⁻¹ Jᵀ)⁻¹ J v⁻`, `v⁺ = v⁻ + M⁻¹ Jᵀ Λ = (I − M⁻¹Jᵀ(J M⁻¹Jᵀ)⁻¹J) v⁻`, with `J` stacking
//! the rows of every foot in contact after the impact. The map is an M-orthogonal projection,
//! so kinetic energy never increases.

use super::cholesky::{cholesky, solve_in_place};
use super::contact::{delassus_solve, factor_delassus, jt_times, scatter, StanceSet};
use super::feet::{fill_jacobians, fill_positions};
use super::kinematics::forward_kinematics;
use crate::algorithm::crba::crba;
use crate::configuration::check_v;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::DVector;

/// The result of [`impact_map`] (references into `data.contact`).
#[derive(Debug)]
pub struct ImpactSolution<'d, T: Scalar> {
    /// Post-impact velocity v⁺, len nv (`data.contact.v_plus`).
    pub v_plus: &'d DVector<T>,
    /// Impulse on the robot per foot, world frame, N·s; 3 per foot, zero outside the set
    /// (`data.contact.impulse`).
    pub impulse: &'d DVector<T>,
}

/// The plastic impact at `q` (len nq) with pre-impact velocity `v_minus` (len nv) for the feet of
/// `stance` (all feet in contact after the impact). Also leaves M, its factor and the foot
/// Jacobians in `data`.
pub fn impact_map<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
) -> Result<ImpactSolution<'d, T>, DynamicsError> {
    check_v(model, "v_minus", v_minus)?;
    stance.check(model)?;
    crba(model, data, q)?;
    cholesky(model, data)?;
    forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    fill_jacobians(model, data);
    let k = factor_delassus(model, data, stance)?;
    let c = &mut data.contact;
    for r in 0..k {
        let mut s = T::zero();
        for &j in &model.feet[c.row_foot[r]].support {
            s += c.jacobian[(r, j)] * v_minus[j];
        }
        c.rhs[r] = -s;
    }
    delassus_solve(&c.delassus, k, c.rhs.as_mut_slice());
    jt_times(model, stance, &c.jacobian, &c.rhs, &mut c.tmp);
    solve_in_place(model, &data.crba.ltdl, c.tmp.as_mut_slice());
    c.v_plus.copy_from(v_minus);
    c.v_plus += &c.tmp;
    scatter(stance, model.nfeet(), &c.rhs, &mut c.impulse);
    Ok(ImpactSolution {
        v_plus: &c.v_plus,
        impulse: &c.impulse,
    })
}
