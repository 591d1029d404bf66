//! Derivatives of forward dynamics (Carpentier & Mansard 2018), as Pinocchio's
//! `computeABADerivatives`: with q̈ = FD(q, v, τ) and τ = RNEA(q, v, q̈),
//! `∂q̈/∂q = −M⁻¹ ∂RNEA/∂q`, `∂q̈/∂v = −M⁻¹ ∂RNEA/∂v` (both at a = q̈) and `∂q̈/∂τ = M⁻¹`.
//!
//! M comes from CRBA and its tree-sparse `LᵀDL` factor; M⁻¹ is formed column by column with the
//! sparse solves, and the two products are dense.

use super::cholesky::{cholesky, solve_in_place};
use super::crba::crba;
use super::rnea::nonlinear_effects;
use super::rnea_derivatives::rnea_derivatives_core;
use crate::configuration::check_v;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::algorithm::dense::gemm;
use nalgebra::{DMatrix, DVector};

/// The results of [`aba_derivatives`] (references into `data.derivatives`).
#[derive(Debug)]
pub struct AbaDerivatives<'d, T: Scalar> {
    /// q̈, len nv.
    pub ddq: &'d DVector<T>,
    /// ∂q̈/∂q in the tangent space, nv × nv.
    pub ddq_dq: &'d DMatrix<T>,
    /// ∂q̈/∂v, nv × nv.
    pub ddq_dv: &'d DMatrix<T>,
    /// ∂q̈/∂τ = M⁻¹, nv × nv (both triangles).
    pub minv: &'d DMatrix<T>,
}

/// Derivatives of forward dynamics at `(q, v, τ)` (lengths nq, nv, nv).
///
/// Results in `data.derivatives.{ddq, ddq_dq, ddq_dv, minv}`; also leaves the RNEA derivatives at
/// a = q̈ in `data.derivatives.{dtau_dq, dtau_dv, dtau_da}`, M and its factor in `data.crba` and
/// b in `data.rnea.nle`.
pub fn aba_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
) -> Result<AbaDerivatives<'d, T>, DynamicsError> {
    check_v(model, "v", v)?;
    check_v(model, "tau", tau)?;
    crba(model, data, q)?;
    cholesky(model, data)?;
    nonlinear_effects(model, data, q, v)?;
    let ws = &mut data.derivatives;
    ws.ddq.copy_from(tau);
    ws.ddq -= &data.rnea.nle;
    solve_in_place(model, &data.crba.ltdl, ws.ddq.as_mut_slice());
    let ddq = std::mem::take(&mut ws.ddq);
    let r = rnea_derivatives_core(model, &mut data.kinematics, ws, q, Some(v), &ddq, true);
    ws.ddq = ddq;
    r?;
    fill_minv(model, &data.crba.ltdl, &mut ws.minv);
    gemm(&mut ws.ddq_dq, -T::one(), &ws.minv, &ws.dtau_dq, T::zero());
    gemm(&mut ws.ddq_dv, -T::one(), &ws.minv, &ws.dtau_dv, T::zero());
    Ok(AbaDerivatives {
        ddq: &ws.ddq,
        ddq_dq: &ws.ddq_dq,
        ddq_dv: &ws.ddq_dv,
        minv: &ws.minv,
    })
}

/// `out = M⁻¹` from the `LᵀDL` factor (column by column; columns are contiguous).
pub(crate) fn fill_minv<T: Scalar>(model: &Model<T>, ltdl: &DMatrix<T>, out: &mut DMatrix<T>) {
    out.fill_with_identity();
    let n = model.nv;
    let s = out.as_mut_slice();
    for c in 0..n {
        solve_in_place(model, ltdl, &mut s[c * n..(c + 1) * n]);
    }
}
