//! Derivatives of forward dynamics (Carpentier & Mansard 2018), as Pinocchio's
//! `computeABADerivatives`: with q̈ = FD(q, v, τ) and τ = RNEA(q, v, q̈),
//! `∂q̈/∂q = −M⁻¹ ∂RNEA/∂q`, `∂q̈/∂v = −M⁻¹ ∂RNEA/∂v` (both at a = q̈) and `∂q̈/∂τ = M⁻¹`.
//!
//! M comes from the velocity half of the RNEA-derivative pass (it does not depend on the
//! acceleration) and its tree-sparse `LᵀDL` factor; M⁻¹ is formed from the factor with
//! column axpys (see `fill_minv`), and the two products share one pass over M⁻¹, skipping the
//! zeros of the tree-sparse ∂τ/∂q and ∂τ/∂v.

use super::cholesky::{cholesky, solve_in_place};
use super::rnea_derivatives::{acceleration_pass, velocity_pass};
use crate::configuration::{check_q, check_v};
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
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
/// a = q̈ in `data.derivatives.{tau, dtau_dq, dtau_dv, dtau_da}`, M and its factor in
/// `data.crba.{mass_matrix, ltdl}` (M from the world-frame composites of the derivative pass, not
/// from [`crate::crba`]: `data.crba.composite` is not touched), b in `data.rnea.nle` and the
/// placements in `data.kinematics.{local, world}`.
pub fn aba_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
) -> Result<AbaDerivatives<'d, T>, DynamicsError> {
    data.check(model)?;
    check_q(model, q)?;
    check_v(model, "v", v)?;
    check_v(model, "tau", tau)?;
    // One velocity pass serves everything: M (= ∂τ/∂a) and ∂τ/∂v do not depend on the
    // acceleration, and b = τ(q, v, 0) is RNEA on the kinematics it caches. So no separate
    // CRBA or nonlinear-effects pass.
    let ws = &mut data.derivatives;
    velocity_pass(model, &mut data.kinematics, ws, q, Some(v))?;
    let mut ddq = std::mem::take(&mut ws.ddq);
    ddq.fill(T::zero());
    acceleration_pass(model, &data.kinematics, ws, Some(v), &ddq, true, false);
    data.rnea.nle.copy_from(&ws.tau);
    data.crba.mass_matrix.copy_from(&ws.dtau_da);
    if let Err(e) = cholesky(model, data) {
        data.derivatives.ddq = ddq;
        return Err(e);
    }
    ddq.copy_from(tau);
    ddq -= &data.rnea.nle;
    solve_in_place(model, &data.crba.ltdl, ddq.as_mut_slice());
    let ws = &mut data.derivatives;
    acceleration_pass(model, &data.kinematics, ws, Some(v), &ddq, true, true);
    ws.ddq = ddq;
    fill_minv(model, &data.crba.ltdl, &mut ws.minv);
    neg_minv_products(&ws.minv, &ws.dtau_dq, &ws.dtau_dv, &mut ws.ddq_dq, &mut ws.ddq_dv);
    Ok(AbaDerivatives {
        ddq: &ws.ddq,
        ddq_dq: &ws.ddq_dq,
        ddq_dv: &ws.ddq_dv,
        minv: &ws.minv,
    })
}

/// `out = M⁻¹` from the `LᵀDL` factor, as `M⁻¹ = L⁻¹ D⁻¹ L⁻ᵀ`, column-major and lower triangle
/// first. Why this order: every step is then an axpy down a contiguous column (it vectorises),
/// where per-column triangular solves walk the parent chain one scalar at a time.
///
/// 1. `out ← L⁻¹` (unit lower, tree-sparse), by pushing each finished column `i` into its
///    ancestors' columns: from `Lᵀ Y = I`, row `j` of `Y = L⁻ᵀ` is column `j` of `L⁻¹`.
/// 2. Column by column, ascending, in place: `X[:, i] = L⁻¹[:, i] / Dᵢ − Σ_{j ∈ anc(i)} L[i][j]
///    X[:, j]` (that is `L X = D⁻¹ L⁻ᵀ`, transposed with `X = Xᵀ`), on rows `≥ i` only: those
///    rows of earlier columns are already final, and the upper triangle is mirrored at the end,
///    so the result is exactly symmetric.
pub(crate) fn fill_minv<T: Scalar>(model: &Model<T>, ltdl: &DMatrix<T>, out: &mut DMatrix<T>) {
    let n = model.nv;
    let l = ltdl.as_slice();
    out.fill_with_identity();
    let s = out.as_mut_slice();
    // Step 1: L⁻¹. Column i is final once every descendant has been pushed into it (all of
    // them have larger indices); it is nonzero only on rows ≥ i.
    for i in (0..n).rev() {
        for &j in model.dof_ancestors(i) {
            let a = l[j * n + i];
            let (left, right) = s.split_at_mut(i * n);
            let src = &right[i..n];
            let dst = &mut left[j * n + i..j * n + n];
            for (d, &x) in dst.iter_mut().zip(src) {
                *d -= a * x;
            }
        }
    }
    // Step 2: lower triangle of M⁻¹, in place.
    for i in 0..n {
        let (left, right) = s.split_at_mut(i * n);
        let col = &mut right[i..n];
        let dinv = T::one() / l[i * n + i];
        for x in col.iter_mut() {
            *x *= dinv;
        }
        for &j in model.dof_ancestors(i) {
            let a = l[j * n + i];
            let src = &left[j * n + i..j * n + n];
            for (d, &x) in col.iter_mut().zip(src) {
                *d -= a * x;
            }
        }
    }
    // Mirror the strict lower triangle into the upper one.
    for c in 0..n {
        for r in c + 1..n {
            s[r * n + c] = s[c * n + r];
        }
    }
}

/// `out_q = −M⁻¹ b_q` and `out_v = −M⁻¹ b_v` (all nv × nv, column-major) in one pass over the
/// columns of M⁻¹. Zero entries of the tree-sparse `b` are skipped; the inner loop is an axpy
/// down a contiguous column, so it vectorises.
fn neg_minv_products<T: Scalar>(
    minv: &DMatrix<T>,
    b_q: &DMatrix<T>,
    b_v: &DMatrix<T>,
    out_q: &mut DMatrix<T>,
    out_v: &mut DMatrix<T>,
) {
    let n = minv.nrows();
    let zero = T::zero();
    let a = minv.as_slice();
    let cols = out_q
        .as_mut_slice()
        .chunks_exact_mut(n)
        .zip(out_v.as_mut_slice().chunks_exact_mut(n))
        .zip(b_q.as_slice().chunks_exact(n).zip(b_v.as_slice().chunks_exact(n)));
    for ((oq, ov), (bq, bv)) in cols {
        oq.fill(zero);
        ov.fill(zero);
        for (p, (&sq, &sv)) in bq.iter().zip(bv).enumerate() {
            let ac = &a[p * n..p * n + n];
            if sq != zero {
                for (o, &x) in oq.iter_mut().zip(ac) {
                    *o -= x * sq;
                }
            }
            if sv != zero {
                for (o, &x) in ov.iter_mut().zip(ac) {
                    *o -= x * sv;
                }
            }
        }
    }
}
