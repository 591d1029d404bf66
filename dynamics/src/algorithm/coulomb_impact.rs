//! The plastic impact map with Coulomb friction at the feet: what a velocity-level contact
//! solver (the simulator's PGS) does to a set of stance feet over one step, as a smooth map
//! that a planner can linearise.
//!
//! [`crate::impact_map`] stops every foot of the set whatever tangential impulse that takes. Here
//! a foot whose sticking impulse Λᵢ leaves the friction cone, ‖Λᵢ,t‖ > μ Λᵢ,z, slides: its
//! impulse is λᵢ (e_z + μ t̂ᵢ), t̂ᵢ the direction of its sticking tangential impulse (the
//! radial projection onto the cone that an isotropic PGS step makes), and only its normal
//! velocity is stopped; with [`SlideRows::NormalAndLateral`] also its velocity across t̂ᵢ,
//! with a free impulse there (the limit of a slow slip, whose direction follows the
//! perturbation). Feet are added to the sliding set until every sticking foot is in its cone.
//!
//! With E the packed impulse basis (k × m: I₃ per sticking foot, (e_z + μ t̂ᵢ) [, t̂ᵢ^⊥] per
//! sliding foot), S the stopped rows (m × k), G = J M⁻¹ Jᵀ and `P = E (S G E)⁻¹ S`:
//! `Λ = −P J v⁻`, `v⁺ = v⁻ + M⁻¹ Jᵀ Λ`. With no foot sliding P = G⁻¹, the plastic map.
//!
//! Derivatives hold the sliding set and the directions t̂ᵢ fixed (a [`Slip`]): with
//! `W = M⁻¹ Jᵀ`, `∂v⁺/∂v⁻ = I − W P J`, `∂Λ/∂q = P (J M⁻¹ ID_q − C_q)`,
//! `∂v⁺/∂q = W ∂Λ/∂q − M⁻¹ ID_q`, ID_q and C_q as for the plastic map.

use super::aba_derivatives::fill_minv;
use super::contact::{scatter, StanceSet};
use super::contact_derivatives::{
    fill_w, impact_derivatives_result, impulse_partials, ImpactDerivatives,
};
use super::impact::impact_map;
use crate::algorithm::dense::gemm;
use crate::configuration::check_v;
use crate::data::Data;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector2};

/// Packed contact rows this map supports: four feet × 3.
const MAX_ROWS: usize = 12;
type RowMatrix<T> = SMatrix<T, MAX_ROWS, MAX_ROWS>;
type RowVector<T> = SVector<T, MAX_ROWS>;

/// Which velocity rows of a sliding foot the map stops, and how its derivatives treat the
/// friction across the slip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlideRows {
    /// The normal velocity only; the foot is free across its slip direction.
    Normal,
    /// The normal velocity and the velocity across t̂ (free impulse there).
    NormalAndLateral,
    /// The map of [`SlideRows::Normal`]; its derivatives add the linearised turn of the
    /// friction with the slip: across t̂, δΛ⊥ = −(μ Λ_z / s) δv⊥ with s the foot's slip speed
    /// after the step (Coulomb's t̂ = −v_t/‖v_t‖). Stiff for a slow slip (the
    /// `NormalAndLateral` limit), free for a fast one (the `Normal` limit).
    Coulomb,
}

/// A sliding foot's row across its slip: absent, stopped, or compliant (per foot, 1/kg).
#[derive(Clone, Copy, Debug)]
enum Lateral<T> {
    Free,
    Stopped,
    Compliant([T; 4]),
}

/// Which stance feet slide, and along which tangential impulse direction (world x, y; unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slip<T: Scalar> {
    /// The sliding feet (a subset of the stance set).
    pub sliding: StanceSet,
    /// Unit direction of foot i's friction impulse (entries of non-sliding feet unused).
    pub direction: [Vector2<T>; 4],
}

impl<T: Scalar> Slip<T> {
    /// No foot slides.
    pub fn none() -> Self {
        Self {
            sliding: StanceSet::from_mask(0),
            direction: [Vector2::zeros(); 4],
        }
    }
}

/// The result of [`coulomb_impact_map`] (references into `data.contact`).
#[derive(Debug)]
pub struct CoulombImpactSolution<'d, T: Scalar> {
    /// Post-impact velocity v⁺ (`data.contact.v_plus`).
    pub v_plus: &'d DVector<T>,
    /// Impulse per foot, world, 3 per foot (`data.contact.impulse`).
    pub impulse: &'d DVector<T>,
    /// The feet that slide and their directions.
    pub slip: Slip<T>,
}

/// The results of [`coulomb_impact_map_derivatives`] (references into `data`).
#[derive(Debug)]
pub struct CoulombImpactDerivatives<'d, T: Scalar> {
    /// v⁺, Λ and their derivatives, as for the plastic map.
    pub impact: ImpactDerivatives<'d, T>,
    /// The slip the derivatives hold fixed.
    pub slip: Slip<T>,
}

/// The impact of `stance` at `(q, v⁻)` with friction coefficient `friction`: the sliding set
/// is found here (see the module docs). Also leaves M, its factor and the foot Jacobians in
/// `data`.
pub fn coulomb_impact_map<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
    friction: T,
    rows: SlideRows,
) -> Result<CoulombImpactSolution<'d, T>, DynamicsError> {
    let (slip, _) = solve(model, data, q, v_minus, stance, friction, rows, None)?;
    Ok(CoulombImpactSolution {
        v_plus: &data.contact.v_plus,
        impulse: &data.contact.impulse,
        slip,
    })
}

/// The impact of `stance` at `(q, v⁻)` with a given slip (no active-set search): the map the
/// derivatives of [`coulomb_impact_map_derivatives`] differentiate.
#[allow(clippy::too_many_arguments)]
pub fn impact_map_with_slip<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
    friction: T,
    rows: SlideRows,
    slip: &Slip<T>,
) -> Result<CoulombImpactSolution<'d, T>, DynamicsError> {
    let (slip, _) = solve(model, data, q, v_minus, stance, friction, rows, Some(slip))?;
    Ok(CoulombImpactSolution {
        v_plus: &data.contact.v_plus,
        impulse: &data.contact.impulse,
        slip,
    })
}

/// [`coulomb_impact_map`] and its derivatives with the slip it finds held fixed. Where no foot
/// slides these are [`crate::impact_map_derivatives`]'. Overwrites `data.derivatives`.
pub fn coulomb_impact_map_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
    friction: T,
    rows: SlideRows,
) -> Result<CoulombImpactDerivatives<'d, T>, DynamicsError> {
    let (slip, p) = solve(model, data, q, v_minus, stance, friction, rows, None)?;
    let Some(p) = p else {
        // `solve` left the plastic map's solution in `data`.
        let impact = super::contact_derivatives::plastic_impact_derivatives(
            model, data, q, v_minus, stance,
        )?;
        return Ok(CoulombImpactDerivatives { impact, slip });
    };
    let k = 3 * stance.len();
    let nv = model.nv;
    let p = match rows {
        SlideRows::Coulomb => {
            let c = slip_compliance(model, data, stance, friction, &slip);
            projector(
                model,
                stance,
                friction,
                Lateral::Compliant(c),
                &slip,
                &delassus_full(data, nv, k),
                k,
            )?
        }
        _ => p,
    };
    // `solve` filled M⁻¹ and W for the sliding case; the partials below leave them.
    impulse_partials(model, data, q, v_minus, stance, true)?;
    let (jac, minv) = (&data.contact.jacobian, &data.derivatives.minv);
    let cd = &mut data.contact_derivatives;
    // ∂Λ/∂q = P (J y − C_q), y = M⁻¹ ID_q; ∂v⁺/∂q = W ∂Λ/∂q − y.
    gemm(&mut cd.y_q, T::one(), minv, &cd.id_q, T::zero());
    let mut r = cd.dl_v.rows_mut(0, k);
    r.copy_from(&cd.c_q.rows(0, k));
    gemm(&mut r, T::one(), &jac.rows(0, k), &cd.y_q, -T::one());
    apply_rows(&p, k, &cd.dl_v, &mut cd.dl_q, T::one());
    cd.v_plus_dq.copy_from(&cd.y_q);
    cd.v_plus_dq.neg_mut();
    gemm(
        &mut cd.v_plus_dq,
        T::one(),
        &cd.w.columns(0, k),
        &cd.dl_q.rows(0, k),
        T::one(),
    );
    // ∂Λ/∂v⁻ = −P J, ∂v⁺/∂v⁻ = I + W ∂Λ/∂v⁻.
    cd.dl_tau.rows_mut(0, k).copy_from(&jac.rows(0, k));
    apply_rows(&p, k, &cd.dl_tau, &mut cd.dl_v, -T::one());
    cd.v_plus_dv.fill_with_identity();
    gemm(
        &mut cd.v_plus_dv,
        T::one(),
        &cd.w.columns(0, k),
        &cd.dl_v.rows(0, k),
        T::one(),
    );
    Ok(CoulombImpactDerivatives {
        impact: impact_derivatives_result(data, k),
        slip,
    })
}

/// `out[0..k] = s · P · inp[0..k]`, column by column.
fn apply_rows<T: Scalar>(p: &RowMatrix<T>, k: usize, inp: &DMatrix<T>, out: &mut DMatrix<T>, s: T) {
    for c in 0..inp.ncols() {
        let x = RowVector::<T>::from_fn(|r, _| if r < k { inp[(r, c)] } else { T::zero() });
        let y = p * x;
        for r in 0..k {
            out[(r, c)] = y[r] * s;
        }
    }
}

/// Solves the map; returns the slip and, where a foot slides, the matrix P (else the plastic
/// map's result is in `data` and P is G⁻¹, not formed).
#[allow(clippy::too_many_arguments)]
fn solve<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    stance: StanceSet,
    friction: T,
    rows: SlideRows,
    given: Option<&Slip<T>>,
) -> Result<(Slip<T>, Option<RowMatrix<T>>), DynamicsError> {
    check_v(model, "v_minus", v_minus)?;
    let k = 3 * stance.len();
    if k > MAX_ROWS {
        return Err(DynamicsError::BadStance(stance.0));
    }
    // The plastic map first: it fills M, its factor and the Jacobian rows, and its impulse
    // classifies the feet.
    impact_map(model, data, q, v_minus, stance)?;
    let mut slip = match given {
        Some(s) => Slip {
            sliding: StanceSet(s.sliding.0 & stance.0),
            direction: s.direction,
        },
        None => Slip::none(),
    };
    if given.is_none() {
        let lam = packed_impulse(model, stance, &data.contact.impulse);
        add_violations(model, stance, friction, &lam, &mut slip);
    }
    if slip.sliding.is_empty() {
        return Ok((slip, None));
    }
    let nv = model.nv;
    fill_minv(model, &data.crba.ltdl, &mut data.derivatives.minv);
    fill_w(
        &data.derivatives.minv,
        &data.contact.jacobian,
        k,
        &mut data.contact_derivatives.dl_tau,
        &mut data.contact_derivatives.w,
    );
    let g = delassus_full(data, nv, k);
    let jac = &data.contact.jacobian;
    let jv = RowVector::<T>::from_fn(|r, _| {
        if r < k {
            (0..nv).fold(T::zero(), |acc, j| acc + jac[(r, j)] * v_minus[j])
        } else {
            T::zero()
        }
    });
    let mut p;
    let mut lam;
    loop {
        let lateral = if rows == SlideRows::NormalAndLateral {
            Lateral::Stopped
        } else {
            Lateral::Free
        };
        p = projector(model, stance, friction, lateral, &slip, &g, k)?;
        lam = -(p * jv);
        let before = slip.sliding;
        if given.is_none() {
            add_violations(model, stance, friction, &lam, &mut slip);
        }
        if slip.sliding == before {
            break;
        }
    }
    // v⁺ = v⁻ + W Λ, impulses scattered per foot.
    let cd = &data.contact_derivatives;
    let c = &mut data.contact;
    for r in 0..k {
        c.rhs[r] = lam[r];
    }
    c.v_plus.copy_from(v_minus);
    for j in 0..nv {
        let mut s = T::zero();
        for r in 0..k {
            s += cd.w[(j, r)] * lam[r];
        }
        c.v_plus[j] += s;
    }
    scatter(stance, model.nfeet(), &c.rhs, &mut c.impulse);
    Ok((slip, Some(p)))
}

/// G = J W (packed k rows; `data.contact.jacobian` and `data.contact_derivatives.w` filled).
fn delassus_full<T: Scalar>(data: &Data<T>, nv: usize, k: usize) -> RowMatrix<T> {
    let (jac, w) = (&data.contact.jacobian, &data.contact_derivatives.w);
    RowMatrix::<T>::from_fn(|r, s| {
        if r < k && s < k {
            (0..nv).fold(T::zero(), |acc, j| acc + jac[(r, j)] * w[(j, s)])
        } else {
            T::zero()
        }
    })
}

/// Per sliding foot, the compliance s / (μ Λ_z) of the friction across its slip, from the
/// solved v⁺ and impulses in `data` (s floored at 1 mm/s: a slip slower than that is stopped).
fn slip_compliance<T: Scalar>(
    model: &Model<T>,
    data: &Data<T>,
    stance: StanceSet,
    mu: T,
    slip: &Slip<T>,
) -> [T; 4] {
    let (jac, v, imp) = (
        &data.contact.jacobian,
        &data.contact.v_plus,
        &data.contact.impulse,
    );
    let mut out = [T::zero(); 4];
    let mut r = 0;
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        if slip.sliding.contains(f) {
            let vt =
                |row: usize| (0..model.nv).fold(T::zero(), |acc, j| acc + jac[(row, j)] * v[j]);
            let speed = (vt(r).powi(2) + vt(r + 1).powi(2))
                .sqrt()
                .max(crate::scalar::cst(1e-3));
            let lz = imp[3 * f + 2].max(crate::scalar::cst(1e-12));
            out[f] = speed / (mu * lz);
        }
        r += 3;
    }
    out
}

/// The stance feet's impulses, packed in stance order.
fn packed_impulse<T: Scalar>(
    model: &Model<T>,
    stance: StanceSet,
    full: &DVector<T>,
) -> RowVector<T> {
    let mut out = RowVector::<T>::zeros();
    let mut r = 0;
    for f in 0..model.nfeet() {
        if stance.contains(f) {
            for a in 0..3 {
                out[r + a] = full[3 * f + a];
            }
            r += 3;
        }
    }
    out
}

/// Adds every sticking stance foot whose packed impulse leaves the cone, with its direction.
fn add_violations<T: Scalar>(
    model: &Model<T>,
    stance: StanceSet,
    mu: T,
    lam: &RowVector<T>,
    slip: &mut Slip<T>,
) {
    let mut r = 0;
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        let (tx, ty, z) = (lam[r], lam[r + 1], lam[r + 2]);
        r += 3;
        let t = (tx * tx + ty * ty).sqrt();
        if !slip.sliding.contains(f) && z > T::zero() && t > mu * z * crate::scalar::cst(1.0 + 1e-9)
        {
            slip.sliding = StanceSet(slip.sliding.0 | (1 << f));
            slip.direction[f] = Vector2::new(tx / t, ty / t);
        }
    }
}

/// P = E (S G E)⁻¹ S for `slip` (packed k rows; see the module docs).
fn projector<T: Scalar>(
    model: &Model<T>,
    stance: StanceSet,
    mu: T,
    lateral: Lateral<T>,
    slip: &Slip<T>,
    g: &RowMatrix<T>,
    k: usize,
) -> Result<RowMatrix<T>, DynamicsError> {
    let with_lateral = !matches!(lateral, Lateral::Free);
    let mut compliance = RowVector::<T>::zeros();
    let mut e = RowMatrix::<T>::zeros();
    let mut m = 0;
    let mut r = 0;
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        if slip.sliding.contains(f) {
            let t = slip.direction[f];
            e[(r, m)] = mu * t.x;
            e[(r + 1, m)] = mu * t.y;
            e[(r + 2, m)] = T::one();
            m += 1;
            if with_lateral {
                e[(r, m)] = -t.y;
                e[(r + 1, m)] = t.x;
                if let Lateral::Compliant(c) = lateral {
                    compliance[m] = c[f];
                }
                m += 1;
            }
        } else {
            for a in 0..3 {
                e[(r + a, m + a)] = T::one();
            }
            m += 3;
        }
        r += 3;
    }
    debug_assert_eq!(r, k);
    // S is Eᵀ except for a sliding foot's first column, which stops only the normal row.
    let mut s = e.transpose();
    let mut col = 0;
    for f in 0..model.nfeet() {
        if !stance.contains(f) {
            continue;
        }
        if slip.sliding.contains(f) {
            let rr = 3 * (0..f).filter(|&i| stance.contains(i)).count();
            s[(col, rr)] = T::zero();
            s[(col, rr + 1)] = T::zero();
            col += if with_lateral { 2 } else { 1 };
        } else {
            col += 3;
        }
    }
    let mut gs = s * g * e;
    for i in 0..m {
        gs[(i, i)] += compliance[i];
    }
    for i in m..MAX_ROWS {
        gs[(i, i)] = T::one();
    }
    let inv = gs.try_inverse().ok_or(DynamicsError::SingularContact)?;
    let mut inv_m = RowMatrix::<T>::zeros();
    inv_m
        .view_mut((0, 0), (m, m))
        .copy_from(&inv.view((0, 0), (m, m)));
    Ok(e * inv_m * s)
}
