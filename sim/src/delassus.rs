//! The Delassus matrix `G = J M̃⁻¹ Jᵀ` of the active feet from the tree-sparse factor
//! `M̃ = Lᵀ D L` that `dynamics::cholesky` leaves in `data.crba.ltdl`.
//!
//! **Stop-gap, to move into `dynamics`.** `dynamics` has exactly this as its crate-private
//! `build_delassus`, but its public `delassus()` re-runs CRBA and the factorisation, which would
//! drop the implicit motor terms the simulator adds to M's diagonal, and `Model::dof_parent`
//! (the factor's sparsity) is crate-private too. Requested: a public
//! `delassus_from_factor(model, data, stance)` using the factor and foot Jacobians already in
//! `data`, and a public `dof_parent`. Until then this module rebuilds the sparsity from the
//! public `Model::parent` (same rule as `dynamics/src/model/urdf.rs`) and does the sparse
//! solves itself; `tests/delassus.rs` checks it against `dynamics::delassus` and a dense M⁻¹.
//!
//! With Y = J L⁻¹ (row r: solve Lᵀ yᵀ = J_rᵀ, which keeps the sparsity of foot r's support),
//! G = Y D⁻¹ Yᵀ; two rows share only the dofs common to both supports (the base, or the whole
//! leg for rows of one foot).

use dynamics::Model;
use nalgebra::{DMatrix, SMatrix};
use robot::{NUM_LEGS, NV};

use crate::contact::MAX_ROWS;

const NONE: usize = usize::MAX;

/// The sparsity of the factor and scratch for the rows of Y.
#[derive(Debug, Clone)]
pub struct DelassusBuilder {
    /// Parent dof of each dof in the factor's tree (`NONE` for the root).
    dof_parent: [usize; NV],
    /// Support (ascending velocity indices) of each foot, and its length.
    support: [[usize; NV]; NUM_LEGS],
    support_len: [usize; NUM_LEGS],
    /// Rows of Y = J L⁻¹ for the active rows.
    y: SMatrix<f64, MAX_ROWS, NV>,
    d_inv: [f64; NV],
}

impl DelassusBuilder {
    /// For `model` (nv = 18, four feet).
    pub fn new(model: &Model) -> Self {
        let mut dof_parent = [NONE; NV];
        for (i, p) in dof_parent.iter_mut().enumerate() {
            *p = match i {
                0 => NONE,
                1..=5 => i - 1,
                _ => {
                    let parent = model.parent[i - 5];
                    if parent == 0 {
                        5
                    } else {
                        Model::<f64>::v_index(parent)
                    }
                }
            };
        }
        let mut support = [[0; NV]; NUM_LEGS];
        let mut support_len = [0; NUM_LEGS];
        for (f, foot) in model.feet.iter().enumerate().take(NUM_LEGS) {
            support_len[f] = foot.support.len();
            support[f][..foot.support.len()].copy_from_slice(&foot.support);
        }
        Self { dof_parent, support, support_len, y: SMatrix::zeros(), d_inv: [0.0; NV] }
    }

    /// Builds G (both triangles of the top-left `3·count` block) for the active feet
    /// `foot[..count]` whose Jacobian rows (slot-major, 3 per foot, nv columns) are in
    /// `jacobian`, using the factor `ltdl` of M̃.
    pub fn build(
        &mut self,
        ltdl: &DMatrix<f64>,
        jacobian: &SMatrix<f64, MAX_ROWS, NV>,
        foot: &[usize],
        delassus: &mut SMatrix<f64, MAX_ROWS, MAX_ROWS>,
    ) {
        for j in 0..NV {
            self.d_inv[j] = 1.0 / ltdl[(j, j)];
        }
        let mut x = [0.0; NV];
        for (s, &f) in foot.iter().enumerate() {
            let sup = &self.support[f][..self.support_len[f]];
            for a in 0..3 {
                let r = 3 * s + a;
                for &j in sup {
                    x[j] = jacobian[(r, j)];
                }
                // Lᵀ yᵀ = J_rᵀ over the support (descending: children before ancestors).
                for &i in sup.iter().rev() {
                    let xi = x[i];
                    let mut j = self.dof_parent[i];
                    while j != NONE {
                        x[j] -= ltdl[(i, j)] * xi;
                        j = self.dof_parent[j];
                    }
                }
                for &j in sup {
                    self.y[(r, j)] = x[j];
                    x[j] = 0.0;
                }
            }
        }
        for (s, &fs) in foot.iter().enumerate() {
            for (t, &ft) in foot.iter().enumerate().take(s + 1) {
                let ss = &self.support[fs][..self.support_len[fs]];
                let st = &self.support[ft][..self.support_len[ft]];
                for a in 0..3 {
                    let r = 3 * s + a;
                    for b in 0..3 {
                        let c = 3 * t + b;
                        if c > r {
                            continue;
                        }
                        let mut g = 0.0;
                        for (&j, &j2) in ss.iter().zip(st.iter()) {
                            if j != j2 {
                                break;
                            }
                            g += self.y[(r, j)] * self.y[(c, j)] * self.d_inv[j];
                        }
                        delassus[(r, c)] = g;
                        delassus[(c, r)] = g;
                    }
                }
            }
        }
    }
}
