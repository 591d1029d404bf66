//! Contact-constrained forward dynamics for a set of stance feet (paper eq. 40-41).
//!
//! With `J` the stacked world-aligned Jacobians of the stance feet (3 rows each) the KKT system
//! `[M Jᵀ; J 0] [q̈; −λ] = [τ − b; −J̇ v]` is solved through the Schur complement: with the
//! tree-sparse factor `M = Lᵀ D L`, `Y = J L⁻¹` and the Delassus matrix `G = J M⁻¹ Jᵀ = Y D⁻¹ Yᵀ`
//! (at most 12 × 12 on the A1),
//! `q̈₀ = M⁻¹(τ − b)`, `λ = −G⁻¹ (J̇ v + J q̈₀)`, `q̈ = q̈₀ + M⁻¹ Jᵀ λ`.
//! λ is the contact force on the robot at each stance foot (world frame).

use super::cholesky::{cholesky, solve_in_place, solve_lt_sparse};
use super::feet::{fill_jacobians, fill_positions, fill_velocities_and_drift};
use super::kinematics::complete_from_local;
use crate::algorithm::crba::crba;
use crate::algorithm::rnea::nonlinear_effects_at_placements;
use crate::configuration::check_v;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::{cst, Scalar};
use nalgebra::DVector;

/// A set of feet, as a bitmask: bit `i` = foot `i` of the model (SDK leg `i` on the A1, so
/// `robot::Leg::mask_bit` builds it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct StanceSet(pub u32);

impl StanceSet {
    /// No feet.
    pub const NONE: StanceSet = StanceSet(0);
    /// All four feet of a quadruped.
    pub const ALL4: StanceSet = StanceSet(0b1111);

    /// From a bitmask.
    pub const fn from_mask(mask: u32) -> Self {
        StanceSet(mask)
    }

    /// From a list of legs.
    pub fn from_legs(legs: &[robot::Leg]) -> Self {
        StanceSet(legs.iter().fold(0u32, |m, l| m | l.mask_bit() as u32))
    }

    /// Whether foot `i` is in the set.
    #[inline(always)]
    pub const fn contains(self, i: usize) -> bool {
        i < 32 && self.0 >> i & 1 == 1
    }

    /// Number of feet in the set.
    #[inline(always)]
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether the set is empty.
    #[inline(always)]
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The set with foot `i` added.
    pub const fn with(self, i: usize) -> Self {
        StanceSet(self.0 | 1 << i)
    }

    /// Checks that every foot of the set exists in `model`.
    pub(crate) fn check<T: Scalar>(self, model: &Model<T>) -> Result<(), DynamicsError> {
        if model.nfeet() < 32 && self.0 >> model.nfeet() != 0 {
            Err(DynamicsError::BadStance(self.0))
        } else {
            Ok(())
        }
    }
}

/// The result of [`stance_dynamics`] (references into `data.contact`).
#[derive(Debug)]
pub struct StanceSolution<'d, T: Scalar> {
    /// q̈, len nv (`data.contact.ddq`).
    pub ddq: &'d DVector<T>,
    /// Contact force on the robot at each foot, world frame, N; 3 per foot, zero for swing feet
    /// (`data.contact.force`).
    pub force: &'d DVector<T>,
}

/// Stance-constrained forward dynamics at `(q, v, τ)` (lengths nq, nv, nv) for `stance`.
///
/// Returns q̈ (`data.contact.ddq`) and the contact forces (`data.contact.force`); `J q̈ + J̇ v = 0`
/// holds for every stance foot. Also leaves M and its factor in `data.crba`, b in
/// `data.rnea.nle` and the foot kinematics in `data.feet`. An empty set gives the ABA result.
pub fn stance_dynamics<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
) -> Result<StanceSolution<'d, T>, DynamicsError> {
    check_v(model, "tau", tau)?;
    stance.check(model)?;
    crba(model, data, q)?;
    cholesky(model, data)?;
    nonlinear_effects_at_placements(model, data, v)?;
    // RNEA left the joint placements and body twists at (q, v): reuse them.
    complete_from_local(model, data, v);
    fill_positions(model, data);
    fill_velocities_and_drift(model, data);
    fill_jacobians(model, data);
    let k = factor_delassus(model, data, stance)?;
    let c = &mut data.contact;
    // q̈₀ = M⁻¹ (τ − b).
    for i in 0..model.nv {
        c.ddq[i] = tau[i] - data.rnea.nle[i];
    }
    solve_in_place(model, &data.crba.ltdl, c.ddq.as_mut_slice());
    // rhs = −(J̇ v + J q̈₀) for the active rows, in stance order.
    let mut r = 0;
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        for a in 0..3 {
            let row = 3 * f + a;
            let mut s = data.feet.drift[row];
            for &j in &model.feet[f].support {
                s += c.jacobian[(r, j)] * c.ddq[j];
            }
            c.rhs[r] = -s;
            r += 1;
        }
    }
    delassus_solve(&c.delassus, k, c.rhs.as_mut_slice());
    // q̈ = q̈₀ + M⁻¹ Jᵀ λ.
    jt_times(model, stance, &c.jacobian, &c.rhs, &mut c.tmp);
    solve_in_place(model, &data.crba.ltdl, c.tmp.as_mut_slice());
    c.ddq += &c.tmp;
    scatter(stance, model.nfeet(), &c.rhs, &mut c.force);
    Ok(StanceSolution {
        ddq: &c.ddq,
        force: &c.force,
    })
}

/// Writes the stacked per-row values of the active feet into a 3·nfeet vector (zeros elsewhere).
pub(crate) fn scatter<T: Scalar>(
    stance: StanceSet,
    nfeet: usize,
    packed: &DVector<T>,
    out: &mut DVector<T>,
) {
    out.fill(T::zero());
    let mut r = 0;
    for f in 0..nfeet {
        if stance.contains(f) {
            for a in 0..3 {
                out[3 * f + a] = packed[r];
                r += 1;
            }
        }
    }
}

/// Builds and factors `G` (dense Cholesky in the lower triangle of `data.contact.delassus`).
pub(crate) fn factor_delassus<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    stance: StanceSet,
) -> Result<usize, DynamicsError> {
    let k = build_delassus(model, data, stance)?;
    dense_cholesky(&mut data.contact.delassus, k)?;
    Ok(k)
}

/// Copies the active Jacobian rows into `data.contact.jacobian` and builds `G = J M⁻¹ Jᵀ` (lower
/// triangle of `data.contact.delassus`). Needs the LTDL factor and the foot Jacobians. Returns
/// the number of active rows.
pub(crate) fn build_delassus<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    stance: StanceSet,
) -> Result<usize, DynamicsError> {
    let nv = model.nv;
    let c = &mut data.contact;
    let ltdl = &data.crba.ltdl;
    for j in 0..nv {
        c.d_inv_sqrt[j] = T::one() / ltdl[(j, j)].sqrt();
    }
    let mut k = 0;
    for (f, foot) in model.feet.iter().enumerate() {
        if !stance.contains(f) {
            continue;
        }
        for a in 0..3 {
            // Zero the row first so the stored rows read as the true Jacobian rows.
            for j in 0..nv {
                c.jacobian[(k, j)] = T::zero();
            }
            let z = &mut c.z.as_mut_slice()[k * nv..(k + 1) * nv];
            z.fill(T::zero());
            for &j in &foot.support {
                let x = data.feet.jacobian[(3 * f + a, j)];
                c.jacobian[(k, j)] = x;
                z[j] = x;
            }
            // Row of Y = J L⁻¹ solves Lᵀ yᵀ = Jᵀ and keeps the sparsity of the foot's support;
            // Z = Y D^{-1/2} so that G = Z Zᵀ.
            solve_lt_sparse(model, ltdl, z, &foot.support);
            for &j in &foot.support {
                z[j] *= c.d_inv_sqrt[j];
            }
            c.row_foot[k] = f;
            k += 1;
        }
    }
    // Two rows share only the dofs common to both supports (a common prefix: base, then the
    // shared part of the chain); entries outside a row's support are zero.
    let z = c.z.as_slice();
    for r in 0..k {
        let fr = c.row_foot[r];
        let sr = &model.feet[fr].support;
        let zr = &z[r * nv..(r + 1) * nv];
        let mut common = 0;
        let mut last_foot = usize::MAX;
        for s in 0..=r {
            let fs = c.row_foot[s];
            if fs != last_foot {
                let ss = &model.feet[fs].support;
                common = sr.iter().zip(ss.iter()).take_while(|(a, b)| a == b).count();
                last_foot = fs;
            }
            let zs = &z[s * nv..(s + 1) * nv];
            let mut g = T::zero();
            for &j in &sr[..common] {
                g += zr[j] * zs[j];
            }
            c.delassus[(r, s)] = g;
        }
    }
    Ok(k)
}

/// The Delassus matrix `G = J M⁻¹ Jᵀ` of the stance feet at `q` (len nq), what a velocity-level
/// contact solver (PGS) iterates on. Rows/columns are the stance feet in increasing foot index,
/// 3 each (world x, y, z).
///
/// Returns the number of rows `3k`; G is the top-left `3k × 3k` block of
/// `data.contact.delassus` (lower triangle only), the stacked stance Jacobian rows are the top
/// `3k` rows of `data.contact.jacobian`. Also leaves M and its factor in `data.crba` (so
/// [`crate::mass_solve_in_place`] applies `M⁻¹`) and the foot kinematics in `data.feet`.
pub fn delassus<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    stance: StanceSet,
) -> Result<usize, DynamicsError> {
    stance.check(model)?;
    crba(model, data, q)?;
    cholesky(model, data)?;
    super::kinematics::forward_kinematics(model, data, q)?;
    fill_positions(model, data);
    fill_jacobians(model, data);
    build_delassus(model, data, stance)
}

/// `out = Jᵀ x` over the active rows (out len nv).
pub(crate) fn jt_times<T: Scalar>(
    model: &Model<T>,
    stance: StanceSet,
    jac: &nalgebra::DMatrix<T>,
    x: &DVector<T>,
    out: &mut DVector<T>,
) {
    out.fill(T::zero());
    let mut r = 0;
    for (f, foot) in model.feet.iter().enumerate() {
        if !stance.contains(f) {
            continue;
        }
        for _ in 0..3 {
            let xr = x[r];
            for &j in &foot.support {
                out[j] += jac[(r, j)] * xr;
            }
            r += 1;
        }
    }
}

/// In-place Cholesky `G = C Cᵀ` of the top-left `k × k` block (lower triangle used).
fn dense_cholesky<T: Scalar>(g: &mut nalgebra::DMatrix<T>, k: usize) -> Result<(), DynamicsError> {
    for j in 0..k {
        let mut d = g[(j, j)];
        for p in 0..j {
            d -= g[(j, p)] * g[(j, p)];
        }
        if d <= cst::<T>(1e-14) * (T::one() + g[(j, j)].abs()) {
            return Err(DynamicsError::SingularContact);
        }
        let d = d.sqrt();
        g[(j, j)] = d;
        for i in j + 1..k {
            let mut s = g[(i, j)];
            for p in 0..j {
                s -= g[(i, p)] * g[(j, p)];
            }
            g[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves `G x = b` in place with the factor of [`dense_cholesky`] (first `k` entries of `x`).
pub(crate) fn delassus_solve<T: Scalar>(c: &nalgebra::DMatrix<T>, k: usize, x: &mut [T]) {
    for i in 0..k {
        let mut s = x[i];
        for p in 0..i {
            s -= c[(i, p)] * x[p];
        }
        x[i] = s / c[(i, i)];
    }
    for i in (0..k).rev() {
        let mut s = x[i];
        for p in i + 1..k {
            s -= c[(p, i)] * x[p];
        }
        x[i] = s / c[(i, i)];
    }
}
