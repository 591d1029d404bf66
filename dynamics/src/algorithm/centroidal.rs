//! Centroidal quantities and energies: total mass, centre of mass, composite inertia about it,
//! momentum, kinetic and potential energy.

use crate::algorithm::crba::crba;
use crate::configuration::{base_placement, check_v};
use crate::data::{Data, HelpersWorkspace};
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::{cst, Scalar};
use nalgebra::{DVector, Vector3};

/// Centroidal quantities at `(q, v)` (lengths nq, nv). Runs [`crba`]: the whole robot's inertia
/// is `composite[0]` (base frame) and the top six rows of `M v` are its spatial momentum in the
/// base frame.
///
/// Returns `data.helpers` with `mass` (kg), `com` (world, m), `inertia_com` (about the CoM, world
/// axes, kg·m²), `linear_momentum` (world, kg·m/s) and `angular_momentum` (about the CoM, world
/// axes, kg·m²/s).
pub fn centroidal<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<&'d HelpersWorkspace<T>, DynamicsError> {
    check_v(model, "v", v)?;
    crba(model, data, q)?;
    let base = base_placement(q)?;
    let m = &data.crba.mass_matrix;
    let y = data.crba.composite[0].to_inertia();
    let mut lin = Vector3::zeros();
    let mut ang = Vector3::zeros();
    for j in 0..model.nv {
        for r in 0..3 {
            lin[r] += m[(r, j)] * v[j];
            ang[r] += m[(3 + r, j)] * v[j];
        }
    }
    // Angular momentum about the CoM: shift the reference point from the base origin to c.
    let ang_c = ang - y.com.cross(&lin);
    let h = &mut data.helpers;
    h.mass = y.mass;
    h.com = base.act_point(&y.com);
    h.inertia_com = base.rotation * y.rotational * base.rotation.transpose();
    h.linear_momentum = base.rotation * lin;
    h.angular_momentum = base.rotation * ang_c;
    Ok(&data.helpers)
}

/// Kinetic energy `½ vᵀ M(q) v` (armature included), J. Runs [`crba`].
pub fn kinetic_energy<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
) -> Result<T, DynamicsError> {
    check_v(model, "v", v)?;
    let m = crba(model, data, q)?;
    let mut e = T::zero();
    for i in 0..model.nv {
        for j in 0..model.nv {
            e += v[i] * m[(i, j)] * v[j];
        }
    }
    Ok(e * cst::<T>(0.5))
}

/// Potential energy `−m gᵀ c` in the model's gravity field (zero at the world origin), J. Runs [`crba`].
pub fn potential_energy<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
) -> Result<T, DynamicsError> {
    crba(model, data, q)?;
    let base = base_placement(q)?;
    let y = data.crba.composite[0].to_inertia();
    Ok(-(y.mass * model.gravity.dot(&base.act_point(&y.com))))
}
