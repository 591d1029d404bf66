//! Derivatives of the stance-constrained dynamics (paper eq. 40-41) and of the plastic impact
//! map, both analytical.
//!
//! Stance: differentiating `M q̈ + b − Jᵀλ = τ`, `J q̈ + J̇ v = 0` at the solution gives
//! `[M Jᵀ; J 0] [δq̈; −δλ] = [δτ − ID_x δx; −C_x δx]` with `ID_x = ∂_x(RNEA(q, v, q̈) − J(q)ᵀλ)` (q̈, λ
//! held) and `C_x = ∂_x(J q̈ + J̇ v)` (q̈ held: the derivative of the stance feet's classical
//! acceleration). With `W = M⁻¹Jᵀ` and `G = J W`: `δλ = G⁻¹(J M⁻¹ ID_x − C_x)`,
//! `δq̈ = W δλ − M⁻¹ ID_x`; for τ, `∂λ/∂τ = −G⁻¹Wᵀ`, `∂q̈/∂τ = M⁻¹ − W G⁻¹ Wᵀ`.
//!
//! Impact: `M(v⁺ − v⁻) = JᵀΛ`, `J v⁺ = 0` has the same structure with
//! `ID_q = ∂_q(M(q)Δv) − ∂_q(J(q)ᵀΛ)` (RNEA derivatives at v = 0, a = Δv, no gravity) and
//! `C_q = ∂_q(J(q) v⁺)`; `∂v⁺/∂v⁻ = I − W G⁻¹ J`. So `∂_q(v⁺)` is analytical, not finite differences.
//!
//! Foot-point partials, for dof j in the support of a foot on body l at p (world), with
//! `β = S_j × v_λ`: `∂_q(ṗ) = ω_j × ṗ − pt(β, p)`,
//! `∂_q(p̈) = ω_j × p̈ − pt(S_j × a_λ + β × (v_l − v_λ), p) − β_ω × ṗ − ω_l × pt(β, p)`,
//! `∂_v(p̈) = pt(S_j × v_l + γ_j, p) + ω_j × ṗ + ω_l × pt(S_j, p)`, where `pt(m, p) = m_lin + m_ang × p`;
//! and `∂(J_iᵀλ)/∂q_j = λ·(ω_anc × J_desc)` with anc/desc the ancestor/descendant of the pair.

use super::aba_derivatives::fill_minv;
use super::contact::{delassus_solve, stance_dynamics, StanceSet};
use super::impact::impact_map;
use super::rnea_derivatives::rnea_derivatives_core;
use crate::configuration::check_v;
use crate::data::Data;
use crate::derivative_data::DerivativeWorkspace;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::algorithm::dense::gemm;
use crate::spatial::Motion;
use nalgebra::{DMatrix, DVector, Vector3, Vector6};

/// The results of [`stance_dynamics_derivatives`] (references into `data`).
#[derive(Debug)]
pub struct StanceDerivatives<'d, T: Scalar> {
    /// q̈ (`data.contact.ddq`).
    pub ddq: &'d DVector<T>,
    /// Contact forces, 3 per foot, world (`data.contact.force`).
    pub force: &'d DVector<T>,
    /// ∂q̈/∂q (tangent space), nv × nv.
    pub ddq_dq: &'d DMatrix<T>,
    /// ∂q̈/∂v, nv × nv.
    pub ddq_dv: &'d DMatrix<T>,
    /// ∂q̈/∂τ, nv × nv.
    pub ddq_dtau: &'d DMatrix<T>,
    /// ∂λ/∂q, 3·nfeet × nv (rows `3i..3i+3` for foot i, zero for swing feet).
    pub force_dq: &'d DMatrix<T>,
    /// ∂λ/∂v, 3·nfeet × nv.
    pub force_dv: &'d DMatrix<T>,
    /// ∂λ/∂τ, 3·nfeet × nv.
    pub force_dtau: &'d DMatrix<T>,
}

/// Derivatives of [`stance_dynamics`] at `(q, v, τ)` for `stance` (any set; the empty set gives
/// the ABA derivatives).
///
/// Results in `data.contact_derivatives.{ddq_dq, ddq_dv, ddq_dtau, force_dq, force_dv,
/// force_dtau}`, besides everything [`stance_dynamics`] fills; `data.derivatives` holds the RNEA
/// derivatives at a = q̈ and `data.derivatives.minv` = M⁻¹.
pub fn stance_dynamics_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
) -> Result<StanceDerivatives<'d, T>, DynamicsError> {
    stance_dynamics(model, data, q, v, tau, stance)?;
    let k = 3 * stance.len();
    let ddq = std::mem::take(&mut data.contact.ddq);
    let r = rnea_derivatives_core(model, &mut data.kinematics, &mut data.derivatives, q, Some(v), &ddq, true);
    data.contact.ddq = ddq;
    r?;
    let ws = &mut data.derivatives;
    let cd = &mut data.contact_derivatives;
    pack(model, stance, &data.contact.force, &mut cd.lambda);
    cd.id_q.copy_from(&ws.dtau_dq);
    subtract_force_partial(model, ws, &data.feet.jacobian, stance, &cd.lambda, &mut cd.id_q);
    cd.id_v.copy_from(&ws.dtau_dv);
    let g = Motion::new(model.gravity, Vector3::zeros());
    foot_acceleration_partials(model, ws, &data.feet.position, stance, g, &mut cd.c_q, &mut cd.c_v);
    fill_minv(model, &data.crba.ltdl, &mut ws.minv);
    let (jac, chol) = (&data.contact.jacobian, &data.contact.delassus);
    let minv = &ws.minv;
    let cd = &mut *cd;
    fill_w(minv, jac, k, &mut cd.dl_tau, &mut cd.w);
    kkt_partial(minv, jac, &cd.w, chol, k, &cd.id_q, &cd.c_q, &mut cd.y_q, &mut cd.dl_q, &mut cd.ddq_dq);
    kkt_partial(minv, jac, &cd.w, chol, k, &cd.id_v, &cd.c_v, &mut cd.y_v, &mut cd.dl_v, &mut cd.ddq_dv);
    // ∂λ/∂τ = −G⁻¹ Wᵀ, ∂q̈/∂τ = M⁻¹ + W ∂λ/∂τ.
    let nc = cd.dl_tau.nrows();
    cd.dl_tau.rows_mut(0, k).tr_copy_from(&cd.w.columns(0, k));
    for c in 0..model.nv {
        delassus_solve(chol, k, &mut cd.dl_tau.as_mut_slice()[c * nc..c * nc + k]);
    }
    cd.dl_tau.rows_mut(0, k).neg_mut();
    cd.ddq_dtau.copy_from(minv);
    gemm(&mut cd.ddq_dtau, T::one(), &cd.w.columns(0, k), &cd.dl_tau.rows(0, k), T::one());
    let rf = &data.contact.row_foot;
    scatter_rows(k, rf, &cd.dl_q, &mut cd.force_dq);
    scatter_rows(k, rf, &cd.dl_v, &mut cd.force_dv);
    scatter_rows(k, rf, &cd.dl_tau, &mut cd.force_dtau);
    Ok(StanceDerivatives {
        ddq: &data.contact.ddq,
        force: &data.contact.force,
        ddq_dq: &cd.ddq_dq,
        ddq_dv: &cd.ddq_dv,
        ddq_dtau: &cd.ddq_dtau,
        force_dq: &cd.force_dq,
        force_dv: &cd.force_dv,
        force_dtau: &cd.force_dtau,
    })
}

/// The results of [`impact_map_derivatives`] (references into `data`).
#[derive(Debug)]
pub struct ImpactDerivatives<'d, T: Scalar> {
    /// v⁺ (`data.contact.v_plus`).
    pub v_plus: &'d DVector<T>,
    /// Impulse per foot, world (`data.contact.impulse`).
    pub impulse: &'d DVector<T>,
    /// ∂v⁺/∂q (tangent space, analytical), nv × nv.
    pub v_plus_dq: &'d DMatrix<T>,
    /// ∂v⁺/∂v⁻ = I − M⁻¹Jᵀ G⁻¹ J, nv × nv.
    pub v_plus_dv: &'d DMatrix<T>,
    /// ∂Λ/∂q, 3·nfeet × nv (rows per foot, zero outside the set).
    pub impulse_dq: &'d DMatrix<T>,
    /// ∂Λ/∂v⁻, 3·nfeet × nv.
    pub impulse_dv: &'d DMatrix<T>,
}

/// Derivatives of [`impact_map`] at `(q, v⁻)` for the feet of `stance` (all feet in contact after
/// the impact). Results in `data.contact_derivatives.{v_plus_dq, v_plus_dv, impulse_dq,
/// impulse_dv}`, besides everything [`impact_map`] fills. Overwrites `data.derivatives`.
pub fn impact_map_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
) -> Result<ImpactDerivatives<'d, T>, DynamicsError> {
    check_v(model, "v_minus", v_minus)?;
    impact_map(model, data, q, v_minus, stance)?;
    plastic_impact_derivatives(model, data, q, v_minus, stance)
}

/// [`impact_map_derivatives`] at the solution [`impact_map`] has just left in `data` (for a
/// caller that solved the map already: the Coulomb map where no foot slides).
pub(crate) fn plastic_impact_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
) -> Result<ImpactDerivatives<'d, T>, DynamicsError> {
    impulse_partials(model, data, q, v_minus, stance, false)?;
    let k = 3 * stance.len();
    let nv = model.nv;
    let (jac, chol, minv) = (&data.contact.jacobian, &data.contact.delassus, &data.derivatives.minv);
    let cd = &mut data.contact_derivatives;
    kkt_partial(minv, jac, &cd.w, chol, k, &cd.id_q, &cd.c_q, &mut cd.y_q, &mut cd.dl_q, &mut cd.v_plus_dq);
    // ∂Λ/∂v⁻ = −G⁻¹J, ∂v⁺/∂v⁻ = I + W ∂Λ/∂v⁻.
    let nc = cd.dl_v.nrows();
    cd.dl_v.rows_mut(0, k).copy_from(&jac.rows(0, k));
    for c in 0..nv {
        delassus_solve(chol, k, &mut cd.dl_v.as_mut_slice()[c * nc..c * nc + k]);
    }
    cd.dl_v.rows_mut(0, k).neg_mut();
    cd.v_plus_dv.fill_with_identity();
    gemm(&mut cd.v_plus_dv, T::one(), &cd.w.columns(0, k), &cd.dl_v.rows(0, k), T::one());
    Ok(impact_derivatives_result(data, k))
}

/// What the derivatives of an impact map share, at the solution in `data` (v⁺ and the
/// impulses Λ of `stance`, held): `C_q = ∂_q(J v⁺)` (packed rows of `c_q`),
/// `ID_q = ∂_q(M Δv) − ∂_q(JᵀΛ)` (`id_q`), M⁻¹ (`data.derivatives.minv`) and `W = M⁻¹Jᵀ` (`w`);
/// with `w_filled` the caller has filled M⁻¹ and W for this (q, stance) already.
pub(crate) fn impulse_partials<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
    w_filled: bool,
) -> Result<(), DynamicsError> {
    let k = 3 * stance.len();
    let ws = &mut data.derivatives;
    let cd = &mut data.contact_derivatives;
    // C_q = ∂_q(J v⁺): world twists at v⁺.
    cd.tmp.fill(T::zero());
    rnea_derivatives_core(model, &mut data.kinematics, ws, q, Some(&data.contact.v_plus), &cd.tmp, false)?;
    foot_velocity_partial(model, ws, &data.feet.position, stance, &mut cd.c_q);
    // ID_q = ∂_q(M Δv) − ∂_q(JᵀΛ).
    cd.tmp.copy_from(&data.contact.v_plus);
    cd.tmp -= v_minus;
    rnea_derivatives_core(model, &mut data.kinematics, ws, q, None, &cd.tmp, false)?;
    pack(model, stance, &data.contact.impulse, &mut cd.lambda);
    cd.id_q.copy_from(&ws.dtau_dq);
    subtract_force_partial(model, ws, &data.feet.jacobian, stance, &cd.lambda, &mut cd.id_q);
    if !w_filled {
        fill_minv(model, &data.crba.ltdl, &mut ws.minv);
        fill_w(&ws.minv, &data.contact.jacobian, k, &mut cd.dl_tau, &mut cd.w);
    }
    Ok(())
}

/// The packed impulse rates (`dl_q`, `dl_v`, first k rows) scattered per foot, and the
/// derivatives' references into `data`.
pub(crate) fn impact_derivatives_result<T: Scalar>(data: &mut Data<T>, k: usize) -> ImpactDerivatives<'_, T> {
    let cd = &mut data.contact_derivatives;
    let rf = &data.contact.row_foot;
    scatter_rows(k, rf, &cd.dl_q, &mut cd.impulse_dq);
    scatter_rows(k, rf, &cd.dl_v, &mut cd.impulse_dv);
    ImpactDerivatives {
        v_plus: &data.contact.v_plus,
        impulse: &data.contact.impulse,
        v_plus_dq: &cd.v_plus_dq,
        v_plus_dv: &cd.v_plus_dv,
        impulse_dq: &cd.impulse_dq,
        impulse_dv: &cd.impulse_dv,
    }
}

/// Solves the differentiated KKT system for one argument: `y = M⁻¹ id`,
/// `dl = G⁻¹(J y − c)` (packed rows), `out = W dl − y`.
#[allow(clippy::too_many_arguments)]
fn kkt_partial<T: Scalar>(
    minv: &DMatrix<T>,
    jac: &DMatrix<T>,
    w: &DMatrix<T>,
    chol: &DMatrix<T>,
    k: usize,
    id: &DMatrix<T>,
    c: &DMatrix<T>,
    y: &mut DMatrix<T>,
    dl: &mut DMatrix<T>,
    out: &mut DMatrix<T>,
) {
    gemm(y, T::one(), minv, id, T::zero());
    out.copy_from(y);
    out.neg_mut();
    if k == 0 {
        return;
    }
    let mut dlk = dl.rows_mut(0, k);
    dlk.copy_from(&c.rows(0, k));
    gemm(&mut dlk, T::one(), &jac.rows(0, k), y, -T::one());
    let nc = dl.nrows();
    for col in 0..y.ncols() {
        delassus_solve(chol, k, &mut dl.as_mut_slice()[col * nc..col * nc + k]);
    }
    gemm(out, T::one(), &w.columns(0, k), &dl.rows(0, k), T::one());
}

/// `W = M⁻¹ Jᵀ` (first k columns) as `(J M⁻¹)ᵀ`, M⁻¹ being symmetric (`scratch`: k × nv rows).
pub(crate) fn fill_w<T: Scalar>(minv: &DMatrix<T>, jac: &DMatrix<T>, k: usize, scratch: &mut DMatrix<T>, w: &mut DMatrix<T>) {
    gemm(&mut scratch.rows_mut(0, k), T::one(), &jac.rows(0, k), minv, T::zero());
    w.columns_mut(0, k).tr_copy_from(&scratch.rows(0, k));
}

/// The active feet's 3-vectors of a 3·nfeet vector, packed in stance order.
fn pack<T: Scalar>(model: &Model<T>, stance: StanceSet, full: &DVector<T>, out: &mut DVector<T>) {
    let mut r = 0;
    for f in 0..model.nfeet() {
        if stance.contains(f) {
            for a in 0..3 {
                out[r] = full[3 * f + a];
                r += 1;
            }
        }
    }
}

/// Packed rows (stance order) → rows `3f..3f+3` of a 3·nfeet × nv matrix, zeros elsewhere.
fn scatter_rows<T: Scalar>(k: usize, row_foot: &[usize], packed: &DMatrix<T>, out: &mut DMatrix<T>) {
    out.fill(T::zero());
    for r in 0..k {
        let full = 3 * row_foot[r] + r % 3;
        out.row_mut(full).copy_from(&packed.row(r));
    }
}

#[inline(always)]
fn pt<T: Scalar>(m: &Motion<T>, p: &Vector3<T>) -> Vector3<T> {
    m.linear + m.angular.cross(p)
}

#[inline(always)]
fn ang<T: Scalar>(s: &Vector6<T>) -> Vector3<T> {
    Vector3::new(s[3], s[4], s[5])
}

#[inline(always)]
fn col3<T: Scalar>(jac: &DMatrix<T>, row: usize, c: usize) -> Vector3<T> {
    Vector3::new(jac[(row, c)], jac[(row + 1, c)], jac[(row + 2, c)])
}

/// `out −= ∂(J(q)ᵀ λ)/∂q` for world-frame forces λ (packed, stance order) held fixed.
fn subtract_force_partial<T: Scalar>(
    model: &Model<T>,
    ws: &DerivativeWorkspace<T>,
    jac: &DMatrix<T>,
    stance: StanceSet,
    lambda: &DVector<T>,
    out: &mut DMatrix<T>,
) {
    let mut r = 0;
    for (f, foot) in model.feet.iter().enumerate() {
        if !stance.contains(f) {
            continue;
        }
        let lam = Vector3::new(lambda[r], lambda[r + 1], lambda[r + 2]);
        r += 3;
        let sup = &foot.support;
        for (ii, &i) in sup.iter().enumerate() {
            let ji = col3(jac, 3 * f, i);
            let wi = ang(&ws.motion_subspace[i]);
            for (jj, &j) in sup.iter().enumerate() {
                let x = if (i < 6 && j < 6) || jj <= ii {
                    ang(&ws.motion_subspace[j]).cross(&ji)
                } else {
                    wi.cross(&col3(jac, 3 * f, j))
                };
                out[(i, j)] -= lam.dot(&x);
            }
        }
    }
}

/// `C_q`, `C_v`: partials of the stance feet's classical accelerations (packed rows), with the
/// world kinematics of the last derivative core run (at a = q̈, gravity `g` folded in).
fn foot_acceleration_partials<T: Scalar>(
    model: &Model<T>,
    ws: &DerivativeWorkspace<T>,
    positions: &[Vector3<T>],
    stance: StanceSet,
    g: Motion<T>,
    c_q: &mut DMatrix<T>,
    c_v: &mut DMatrix<T>,
) {
    let mut r = 0;
    for (f, foot) in model.feet.iter().enumerate() {
        if !stance.contains(f) {
            continue;
        }
        let p = positions[f];
        let l = foot.body;
        let vl = ws.velocity[l];
        let al = ws.acceleration_gf[l] + g;
        let pd = pt(&vl, &p);
        let pdd = pt(&al, &p) + vl.angular.cross(&pd);
        for a in 0..3 {
            for c in 0..model.nv {
                c_q[(r + a, c)] = T::zero();
                c_v[(r + a, c)] = T::zero();
            }
        }
        for &j in &foot.support {
            let s = Motion::from_vector(&ws.motion_subspace[j]);
            let (vp, ap) = (ws.parent_velocity[j], ws.parent_acceleration_gf[j] + g);
            let beta = s.cross(&vp);
            let dq = s.angular.cross(&pdd)
                - pt(&(s.cross(&ap) + beta.cross(&(vl - vp))), &p)
                - beta.angular.cross(&pd)
                - vl.angular.cross(&pt(&beta, &p));
            let gamma = Motion::from_vector(&ws.gamma[j]);
            let dv = pt(&(s.cross(&vl) + gamma), &p) + s.angular.cross(&pd) + vl.angular.cross(&pt(&s, &p));
            for a in 0..3 {
                c_q[(r + a, j)] = dq[a];
                c_v[(r + a, j)] = dv[a];
            }
        }
        r += 3;
    }
}

/// `C_q = ∂_q(J v)` of the feet of `stance` (packed rows), with the world twists of the last core run.
fn foot_velocity_partial<T: Scalar>(
    model: &Model<T>,
    ws: &DerivativeWorkspace<T>,
    positions: &[Vector3<T>],
    stance: StanceSet,
    c_q: &mut DMatrix<T>,
) {
    let mut r = 0;
    for (f, foot) in model.feet.iter().enumerate() {
        if !stance.contains(f) {
            continue;
        }
        let p = positions[f];
        let pd = pt(&ws.velocity[foot.body], &p);
        for a in 0..3 {
            for c in 0..model.nv {
                c_q[(r + a, c)] = T::zero();
            }
        }
        for &j in &foot.support {
            let s = Motion::from_vector(&ws.motion_subspace[j]);
            let beta = s.cross(&ws.parent_velocity[j]);
            let dq = s.angular.cross(&pd) - pt(&beta, &p);
            for a in 0..3 {
                c_q[(r + a, j)] = dq[a];
            }
        }
        r += 3;
    }
}
