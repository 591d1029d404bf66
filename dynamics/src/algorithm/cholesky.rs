//! Tree-sparse factorisation `M = Lᵀ D L` of the mass matrix (Featherstone, RBDA §6.5, "LTDL"),
//! and solves with it. L is unit lower triangular with the sparsity of the kinematic tree
//! (`L[i][j] ≠ 0` only for `j` an ancestor dof of `i`), so factor and solves cost O(nv·depth).

use crate::data::Data;
use crate::error::{check_len, DynamicsError};
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::{DMatrix, DVector};

/// Factors `data.crba.mass_matrix` (from [`crate::crba`]) into `data.crba.ltdl`.
pub fn cholesky<T: Scalar>(model: &Model<T>, data: &mut Data<T>) -> Result<(), DynamicsError> {
    data.check(model)?;
    data.crba.ltdl.copy_from(&data.crba.mass_matrix);
    let n = model.nv;
    // Column-major storage: entry (r, c) at c·n + r.
    let h = data.crba.ltdl.as_mut_slice();
    for k in (0..n).rev() {
        let hkk = h[k * n + k];
        if hkk <= T::zero() {
            return Err(DynamicsError::SingularMassMatrix);
        }
        let ancestors = model.dof_ancestors(k);
        for (m, &i) in ancestors.iter().enumerate() {
            let a = h[i * n + k] / hkk;
            // j = i, then i's ancestors, which are the rest of k's.
            h[i * n + i] -= a * h[i * n + k];
            for &j in &ancestors[m + 1..] {
                let hkj = h[j * n + k];
                h[j * n + i] -= a * hkj;
            }
            h[i * n + k] = a;
        }
    }
    Ok(())
}

/// Solves `Lᵀ x = b` in place (x overwrites b).
#[inline]
pub(crate) fn solve_lt<T: Scalar>(model: &Model<T>, l: &DMatrix<T>, x: &mut [T]) {
    let n = l.nrows();
    let l = l.as_slice();
    for i in (0..x.len()).rev() {
        let xi = x[i];
        for &j in model.dof_ancestors(i) {
            x[j] -= l[j * n + i] * xi;
        }
    }
}

/// Solves `Lᵀ x = b` in place when b is zero outside `support` (an ancestor-closed, ascending
/// list of dofs): x keeps that sparsity, so only the support is visited.
#[inline]
pub(crate) fn solve_lt_sparse<T: Scalar>(
    model: &Model<T>,
    l: &DMatrix<T>,
    x: &mut [T],
    support: &[usize],
) {
    let n = l.nrows();
    let l = l.as_slice();
    for &i in support.iter().rev() {
        let xi = x[i];
        for &j in model.dof_ancestors(i) {
            x[j] -= l[j * n + i] * xi;
        }
    }
}

/// Solves `L x = b` in place.
#[inline]
pub(crate) fn solve_l<T: Scalar>(model: &Model<T>, l: &DMatrix<T>, x: &mut [T]) {
    let n = l.nrows();
    let l = l.as_slice();
    for i in 0..x.len() {
        let mut s = x[i];
        for &j in model.dof_ancestors(i) {
            s -= l[j * n + i] * x[j];
        }
        x[i] = s;
    }
}

/// Solves `M x = b` in place with the factor from [`cholesky`] (x, b len nv).
pub fn mass_solve_in_place<T: Scalar>(
    model: &Model<T>,
    data: &Data<T>,
    x: &mut DVector<T>,
) -> Result<(), DynamicsError> {
    data.check(model)?;
    check_len("x", model.nv, x.len())?;
    solve_in_place(model, &data.crba.ltdl, x.as_mut_slice());
    Ok(())
}

/// `x ← M⁻¹ x` given the LTDL factor.
#[inline]
pub(crate) fn solve_in_place<T: Scalar>(model: &Model<T>, ltdl: &DMatrix<T>, x: &mut [T]) {
    solve_lt(model, ltdl, x);
    for (i, xi) in x.iter_mut().enumerate() {
        *xi /= ltdl[(i, i)];
    }
    solve_l(model, ltdl, x);
}
