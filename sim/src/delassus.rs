//! The Delassus matrix `G = J M̃⁻¹ Jᵀ` of the active contact points from the tree-sparse factor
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
//! With Y = J L⁻¹ (row r: solve Lᵀ yᵀ = J_rᵀ, which keeps the sparsity of point r's support: the
//! support is closed under the factor's parents), G = Y D⁻¹ Yᵀ; two rows share only the dofs
//! common to both supports, the common prefix of the two ascending lists: the base for points on
//! different legs or on the trunk, the leg's joints down to the higher of the two bodies for two
//! points of one leg (a knee and its foot share base, hip and thigh).

use dynamics::Model;
use nalgebra::{DMatrix, SMatrix};
use robot::{NUM_LEGS, NV};

use crate::contact::body::BodyPoints;
use crate::contact::{MAX_CONTACTS, MAX_ROWS};

const NONE: usize = usize::MAX;

/// The sparsity of the factor and scratch for the rows of Y.
#[derive(Debug, Clone)]
pub struct DelassusBuilder {
    /// Parent dof of each dof in the factor's tree (`NONE` for the root).
    dof_parent: [usize; NV],
    /// Support (ascending velocity indices) of each contact point (feet, then body points),
    /// and its length.
    support: [[usize; NV]; MAX_CONTACTS],
    support_len: [usize; MAX_CONTACTS],
    /// Rows of Y = J L⁻¹ for the active rows.
    y: SMatrix<f64, MAX_ROWS, NV>,
    d_inv: [f64; NV],
}

impl DelassusBuilder {
    /// For `model` (nv = 18, four feet) and its body points.
    pub fn new(model: &Model, body: &BodyPoints) -> Self {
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
        let mut support = [[0; NV]; MAX_CONTACTS];
        let mut support_len = [0; MAX_CONTACTS];
        for c in 0..MAX_CONTACTS {
            let s: &[usize] = if c < NUM_LEGS { &model.feet[c].support } else { body.support(c - NUM_LEGS) };
            support_len[c] = s.len();
            support[c][..s.len()].copy_from_slice(s);
        }
        Self { dof_parent, support, support_len, y: SMatrix::zeros(), d_inv: [0.0; NV] }
    }

    /// Builds G (both triangles of the top-left `3·count` block) for the active contact points
    /// `point[..count]` (feet `0..4`, body point `b` as `4 + b`) whose Jacobian rows (slot-major,
    /// 3 per point, nv columns) are in `jacobian`, using the factor `ltdl` of M̃.
    pub fn build(&mut self, ltdl: &DMatrix<f64>, jacobian: &SMatrix<f64, MAX_ROWS, NV>, point: &[usize], delassus: &mut SMatrix<f64, MAX_ROWS, MAX_ROWS>) {
        for j in 0..NV {
            self.d_inv[j] = 1.0 / ltdl[(j, j)];
        }
        let mut x = [0.0; NV];
        for (s, &f) in point.iter().enumerate() {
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
        for (s, &fs) in point.iter().enumerate() {
            for (t, &ft) in point.iter().enumerate().take(s + 1) {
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
