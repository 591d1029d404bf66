//! A small dense product `C ← α A B + β C` that never allocates (nalgebra's `gemm` hands f64
//! products to `matrixmultiply`, which allocates packing buffers on every call). Column-major
//! loops (the inner one runs down a column, so it vectorises), and zero entries of B are skipped:
//! the derivative matrices are tree-sparse.

use crate::scalar::Scalar;
use nalgebra::{Dim, Matrix, RawStorage, RawStorageMut};

/// `c ← alpha · a · b + beta · c` (dimensions checked by assertion: internal use only).
#[inline]
pub(crate) fn gemm<T, R1, C1, S1, R2, C2, S2, R3, C3, S3>(
    c: &mut Matrix<T, R3, C3, S3>,
    alpha: T,
    a: &Matrix<T, R1, C1, S1>,
    b: &Matrix<T, R2, C2, S2>,
    beta: T,
) where
    T: Scalar,
    R1: Dim,
    C1: Dim,
    R2: Dim,
    C2: Dim,
    R3: Dim,
    C3: Dim,
    S1: RawStorage<T, R1, C1>,
    S2: RawStorage<T, R2, C2>,
    S3: RawStorageMut<T, R3, C3>,
{
    let (m, n, k) = (c.nrows(), c.ncols(), a.ncols());
    assert!(a.nrows() == m && b.nrows() == k && b.ncols() == n, "gemm dimensions");
    let zero = T::zero();
    for j in 0..n {
        if beta == zero {
            for i in 0..m {
                c[(i, j)] = zero;
            }
        } else if beta != T::one() {
            for i in 0..m {
                c[(i, j)] *= beta;
            }
        }
        for p in 0..k {
            // SAFETY: p < k = b.nrows(), j < n = b.ncols(), i < m = a.nrows() = c.nrows()
            // (asserted above).
            let s = unsafe { *b.get_unchecked((p, j)) };
            if s == zero {
                continue;
            }
            let s = alpha * s;
            for i in 0..m {
                unsafe {
                    *c.get_unchecked_mut((i, j)) += *a.get_unchecked((i, p)) * s;
                }
            }
        }
    }
}
