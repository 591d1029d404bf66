//! The Delassus matrix `G = J M̃⁻¹ Jᵀ` of the active contact points from the tree-sparse factor
//! `M̃ = Lᵀ D L` that `dynamics::cholesky` leaves in `data.crba.ltdl`.
//!
//! **Stop-gap, to move into `dynamics`.** `dynamics` has the same as its crate-private
//! `build_delassus`, but its public `delassus()` re-runs CRBA and the factorisation, which would
//! drop the implicit motor terms the simulator adds to M's diagonal. Requested: a public
//! `delassus_from_factor(model, data, stance)` using the factor and foot Jacobians already in
//! `data`. Until then this module does the sparse solves itself; `tests/delassus.rs` checks it
//! against `dynamics::delassus` and a dense M⁻¹.
//!
//! With Y = J L⁻¹ (row r: solve Lᵀ yᵀ = J_rᵀ, which keeps the sparsity of point r's support),
//! G = Y D⁻¹ Yᵀ. A point's support is a path of the factor's tree (the root's chain down to the
//! point's body, [`Model::dof_ancestors`]), so every later entry of the ascending list descends
//! from every earlier one: entry m of y is J_r at that dof minus L·y over the later entries,
//! gathered in a register from the deepest up. That is the same arithmetic, in the same order, as
//! pushing each finished entry into its ancestors, without the round trips through memory.
//! Two rows share only the dofs common to both supports, the common prefix of the two lists
//! (fixed per pair of points): the base for points on different legs or on the trunk, the leg's
//! joints down to the higher of the two bodies for two points of one leg (a knee and its foot
//! share base, hip and thigh).

use dynamics::Model;
use nalgebra::{DMatrix, SMatrix};
use robot::{NUM_LEGS, NV};

use crate::contact::body::BodyPoints;
use crate::contact::{MAX_CONTACTS, MAX_ROWS};

/// The supports of the contact points, their shared prefixes, and scratch for the rows of Y.
#[derive(Debug, Clone)]
pub struct DelassusBuilder {
    /// Support (ascending velocity indices) of each contact point (feet, then body points),
    /// and its length.
    support: [[usize; NV]; MAX_CONTACTS],
    support_len: [usize; MAX_CONTACTS],
    /// Length of the common prefix of the supports of two points.
    shared: [[u8; MAX_CONTACTS]; MAX_CONTACTS],
    /// Rows of Y = J L⁻¹ for the active rows, entry m at the row's point's support[m].
    y: [[f64; NV]; MAX_ROWS],
    d_inv: [f64; NV],
}

impl DelassusBuilder {
    /// For `model` (nv = 18, four feet) and its body points.
    ///
    /// # Panics
    /// If a point's support is not the path of the factor's tree from the root to its body (a
    /// model that breaks the rule the solves rely on; not data).
    pub fn new(model: &Model, body: &BodyPoints) -> Self {
        let mut support = [[0; NV]; MAX_CONTACTS];
        let mut support_len = [0; MAX_CONTACTS];
        for c in 0..MAX_CONTACTS {
            let s: &[usize] = if c < NUM_LEGS { &model.feet[c].support } else { body.support(c - NUM_LEGS) };
            for (m, &j) in s.iter().enumerate() {
                assert!(model.dof_ancestors(j).iter().rev().eq(s[..m].iter()), "support of contact point {c} is not a path of the factor's tree");
            }
            support_len[c] = s.len();
            support[c][..s.len()].copy_from_slice(s);
        }
        let mut shared = [[0u8; MAX_CONTACTS]; MAX_CONTACTS];
        for a in 0..MAX_CONTACTS {
            for b in 0..MAX_CONTACTS {
                let (sa, sb) = (&support[a][..support_len[a]], &support[b][..support_len[b]]);
                shared[a][b] = sa.iter().zip(sb).take_while(|(x, y)| x == y).count() as u8;
            }
        }
        Self { support, support_len, shared, y: [[0.0; NV]; MAX_ROWS], d_inv: [0.0; NV] }
    }

    /// Builds G (both triangles of the top-left `3·count` block) for the active contact points
    /// `point[..count]` (feet `0..4`, body point `b` as `4 + b`) whose Jacobian rows (slot-major,
    /// 3 per point, nv columns) are in `jacobian`, using the factor `ltdl` of M̃.
    pub fn build(&mut self, ltdl: &DMatrix<f64>, jacobian: &SMatrix<f64, MAX_ROWS, NV>, point: &[usize], delassus: &mut SMatrix<f64, MAX_ROWS, MAX_ROWS>) {
        for j in 0..NV {
            self.d_inv[j] = 1.0 / ltdl[(j, j)];
        }
        // Column-major: L[i][j] at j·nv + i.
        let l = ltdl.as_slice();
        for (s, &f) in point.iter().enumerate() {
            let sup = &self.support[f][..self.support_len[f]];
            for a in 0..3 {
                let r = 3 * s + a;
                let y = &mut self.y[r];
                for m in (0..sup.len()).rev() {
                    let j = sup[m];
                    let col = &l[j * NV..(j + 1) * NV];
                    let mut acc = jacobian[(r, j)];
                    for n in (m + 1..sup.len()).rev() {
                        acc -= col[sup[n]] * y[n];
                    }
                    y[m] = acc;
                }
            }
        }
        for (s, &fs) in point.iter().enumerate() {
            let ss = &self.support[fs][..self.support_len[fs]];
            for (t, &ft) in point.iter().enumerate().take(s + 1) {
                let common = &ss[..usize::from(self.shared[fs][ft])];
                for a in 0..3 {
                    let r = 3 * s + a;
                    for b in 0..3 {
                        let c = 3 * t + b;
                        if c > r {
                            continue;
                        }
                        let (yr, yc) = (&self.y[r], &self.y[c]);
                        let mut g = 0.0;
                        for (m, &j) in common.iter().enumerate() {
                            g += yr[m] * yc[m] * self.d_inv[j];
                        }
                        delassus[(r, c)] = g;
                        delassus[(c, r)] = g;
                    }
                }
            }
        }
    }
}
