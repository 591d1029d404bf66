//! The discrete step over one knot Δ that the backward pass linearises (the system's
//! `exact_flow`): semi-implicit Euler with a trapezoidal position update,
//!
//! v' = v + h·q̈_S(q, v, u),   q' = q ⊕ h·(v + v')/2.
//!
//! Why this step: the rollout it must predict is itself a 1 ms time-stepping simulation, so
//! RK4's accuracy buys nothing at 4× the cost (planner.md §1), and the trapezoidal position
//! update gives ∂q'/∂u = h²/2·M_S⁻¹, the zero-order-hold value, where plain semi-implicit
//! Euler (q' = q ⊕ h·v') doubles it. The measured one-knot prediction errors against the
//! simulator are in the crate's README and `tests/prediction.rs`.
//!
//! Jacobians (tangent coordinates; J_q, J_w the Jacobians of q ⊕ w):
//! ∂v'/∂(q, v, u) = (h·F_q, I + h·F_v, h·F_u), ∂w/∂(·) = h/2·(∂v/∂(·) + ∂v'/∂(·)),
//! ∂q'/∂q = J_q + J_w·∂w/∂q, ∂q'/∂v = J_w·∂w/∂v, ∂q'/∂u = J_w·∂w/∂u.

use crate::system::{A1Data, Torques};
use dynamics::chart::{integrate_state, integrate_state_jacobians, State, StateMatrix, StateTangent};
use dynamics::{
    aba, aba_derivatives, coulomb_impact_map, coulomb_impact_map_derivatives, impact_map, impact_map_derivatives, stance_dynamics, stance_dynamics_derivatives,
    Data, DynamicsError, Model, SlideRows, StanceSet,
};
use hilqr::system::{InputMatrix, TangentMatrix};
use nalgebra::{DMatrix, DVector};
use nalgebra::{SMatrix, SVector};
use robot::{NDX, NQ, NUM_MOTORS, NV};

type M18 = SMatrix<f64, NV, NV>;
type V18 = SVector<f64, NV>;
type B18 = SMatrix<f64, NV, NUM_MOTORS>;

/// Which discrete stance model the backward pass linearises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepModel {
    /// Acceleration-level stance dynamics (eq. 40-41), v' = v + h·q̈_S, q' = q ⊕ h(v + v')/2.
    /// A velocity that moves a stance foot keeps moving it (J q̈ + J̇ v = 0 only holds the
    /// foot's acceleration), where the simulator's contact stops the foot within one step.
    AccelerationTrapezoid,
    /// Velocity-level (time-stepping) stance: a free step v_f = v + h·q̈_free, then the plastic
    /// projection v' = P_S(q)·v_f that stops every stance foot (the impact map), q' = q ⊕ h·v'.
    /// The simulator's structure, without friction limits and Baumgarte.
    ProjectedEuler,
    /// [`StepModel::ProjectedEuler`] with q' = q ⊕ h·(P_S v + v')/2: the zero-order-hold input
    /// gain ∂q'/∂u ≈ h²/2·P M⁻¹ at the price of a second projection.
    ProjectedTrapezoid,
}

/// How the projected steps stop the stance feet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FootContact {
    /// Every stance foot stops (the plastic impact map): unlimited friction.
    Sticking,
    /// Coulomb friction μ: a foot whose sticking impulse leaves the cone slides
    /// ([`dynamics::coulomb_impact_map`]), as the simulator's feet do.
    Coulomb {
        /// μ.
        friction: f64,
        /// The rows a sliding foot keeps stopped.
        rows: SlideRows,
    },
}

/// The stance projection v⁺ of v⁻ at q, with ∂v⁺/∂q and ∂v⁺/∂v⁻ when `want`, and (for the
/// force Jacobians) the impulse and its derivatives left in `dd`.
struct Projection<'d> {
    v_plus: &'d DVector<f64>,
    impulse: &'d DVector<f64>,
    v_plus_dq: Option<&'d DMatrix<f64>>,
    v_plus_dv: Option<&'d DMatrix<f64>>,
    impulse_dq: Option<&'d DMatrix<f64>>,
    impulse_dv: Option<&'d DMatrix<f64>>,
}

fn stance_projection<'d>(
    model: &Model,
    dd: &'d mut Data,
    q: &DVector<f64>,
    v_minus: &DVector<f64>,
    mode: StanceSet,
    contact: FootContact,
    want: bool,
) -> Result<Projection<'d>, DynamicsError> {
    let with_derivatives = |d: dynamics::ImpactDerivatives<'d, f64>| Projection {
        v_plus: d.v_plus,
        impulse: d.impulse,
        v_plus_dq: Some(d.v_plus_dq),
        v_plus_dv: Some(d.v_plus_dv),
        impulse_dq: Some(d.impulse_dq),
        impulse_dv: Some(d.impulse_dv),
    };
    let value_only = |v_plus, impulse| Projection { v_plus, impulse, v_plus_dq: None, v_plus_dv: None, impulse_dq: None, impulse_dv: None };
    Ok(match (contact, want) {
        (FootContact::Sticking, true) => with_derivatives(impact_map_derivatives(model, dd, q, v_minus, mode)?),
        (FootContact::Sticking, false) => {
            let d = impact_map(model, dd, q, v_minus, mode)?;
            value_only(d.v_plus, d.impulse)
        }
        (FootContact::Coulomb { friction, rows }, true) => {
            with_derivatives(coulomb_impact_map_derivatives(model, dd, q, v_minus, mode, friction, rows)?.impact)
        }
        (FootContact::Coulomb { friction, rows }, false) => {
            let d = coulomb_impact_map(model, dd, q, v_minus, mode, friction, rows)?;
            value_only(d.v_plus, d.impulse)
        }
    })
}

/// One step of `h` from x in `mode` with u held under `model_kind`; with `jac`, also
/// A = ∂x'/∂x and B = ∂x'/∂u (tangent coordinates).
#[allow(clippy::too_many_arguments)]
pub fn discrete_step(
    kind: StepModel,
    contact: FootContact,
    model: &Model,
    data: &mut A1Data,
    mode: StanceSet,
    x: &State,
    u: &Torques,
    h: f64,
    jac: Option<(&mut TangentMatrix<NDX>, &mut InputMatrix<NDX, NUM_MOTORS>)>,
) -> Result<State, DynamicsError> {
    match kind {
        StepModel::AccelerationTrapezoid => trapezoid_euler(model, data, mode, x, u, h, jac),
        StepModel::ProjectedEuler => projected(model, contact, data, mode, x, u, h, jac, false),
        StepModel::ProjectedTrapezoid => projected(model, contact, data, mode, x, u, h, jac, true),
    }
}

fn to_m18(m: &nalgebra::DMatrix<f64>) -> M18 {
    M18::from_fn(|r, c| m[(r, c)])
}

/// Free step plus plastic projection (see [`StepModel::ProjectedEuler`]).
#[allow(clippy::too_many_arguments)]
fn projected(
    model: &Model,
    contact: FootContact,
    data: &mut A1Data,
    mode: StanceSet,
    x: &State,
    u: &Torques,
    h: f64,
    jac: Option<(&mut TangentMatrix<NDX>, &mut InputMatrix<NDX, NUM_MOTORS>)>,
    trapezoid: bool,
) -> Result<State, DynamicsError> {
    data.load(x, u);
    let v_now: V18 = x.fixed_rows::<NV>(NQ).into_owned();
    let stance = !mode.is_empty();
    let want = jac.is_some();
    // Free acceleration and its derivatives.
    let (acc, fq, fv, fu) = {
        let (q, v, tau, dd, _) = data.parts_with_scratch();
        if want {
            let d = aba_derivatives(model, dd, q, v, tau)?;
            (V18::from_column_slice(d.ddq.as_slice()), to_m18(d.ddq_dq), to_m18(d.ddq_dv), B18::from_fn(|r, c| d.minv[(r, 6 + c)]))
        } else {
            (V18::from_column_slice(aba(model, dd, q, v, tau)?.as_slice()), M18::zeros(), M18::zeros(), B18::zeros())
        }
    };
    let v_free = v_now + acc * h;
    // v' = P(q) v_free, with ∂v'/∂q (at fixed v_free) and ∂v'/∂v_free.
    let project = |data: &mut A1Data, vin: &V18| -> Result<(V18, M18, M18), DynamicsError> {
        if !stance {
            return Ok((*vin, M18::zeros(), M18::identity()));
        }
        let (q, _, _, dd, buf) = data.parts_with_scratch();
        buf.copy_from_slice(vin.as_slice());
        let p = stance_projection(model, dd, q, buf, mode, contact, want)?;
        let v = V18::from_column_slice(p.v_plus.as_slice());
        Ok((v, p.v_plus_dq.map_or_else(M18::zeros, to_m18), p.v_plus_dv.map_or_else(M18::zeros, to_m18)))
    };
    let (v_next, pq, pv) = project(data, &v_free)?;
    let (v_start, p0q, p0v) = if trapezoid { project(data, &v_now)? } else { (v_next, M18::zeros(), M18::zeros()) };
    let w = if trapezoid { (v_start + v_next) * (0.5 * h) } else { v_next * h };
    let (x_next, dx) = advance(x, &v_now, &v_next, &w)?;
    if let Some((a, b)) = jac {
        let eye = M18::identity();
        let dvn_dq = pq + pv * fq * h;
        let dvn_dv = pv * (eye + fv * h);
        let dvn_du = pv * fu * h;
        let (dw_dq, dw_dv, dw_du) =
            if trapezoid { ((p0q + dvn_dq) * (0.5 * h), (p0v + dvn_dv) * (0.5 * h), dvn_du * (0.5 * h)) } else { (dvn_dq * h, dvn_dv * h, dvn_du * h) };
        write_jacobians(&dx, &StepDerivatives { dvn_dq, dvn_dv, dvn_du, dw_dq, dw_dv, dw_du }, a, b);
    }
    Ok(x_next)
}

/// ∂v'/∂(q, v, u) and ∂w/∂(q, v, u) of one step, w the configuration increment (q' = q ⊕ w).
struct StepDerivatives {
    dvn_dq: M18,
    dvn_dv: M18,
    dvn_du: B18,
    dw_dq: M18,
    dw_dv: M18,
    dw_du: B18,
}

/// x' = (q ⊕ w, v'), and the tangent increment that gives it.
fn advance(x: &State, v_now: &V18, v_next: &V18, w: &V18) -> Result<(State, StateTangent), DynamicsError> {
    let mut dx = StateTangent::zeros();
    dx.fixed_rows_mut::<NV>(0).copy_from(w);
    dx.fixed_rows_mut::<NV>(NV).copy_from(&(v_next - v_now));
    Ok((integrate_state(x, &dx)?, dx))
}

/// A = ∂x'/∂x and B = ∂x'/∂u from the step's derivatives: ∂q'/∂· = J_q·[· = q] + J_w·∂w/∂·.
fn write_jacobians(dx: &StateTangent, d: &StepDerivatives, a: &mut TangentMatrix<NDX>, b: &mut InputMatrix<NDX, NUM_MOTORS>) {
    let (mut jx, mut jw) = (StateMatrix::zeros(), StateMatrix::zeros());
    integrate_state_jacobians(dx, &mut jx, &mut jw);
    let jq: M18 = jx.fixed_view::<NV, NV>(0, 0).into_owned();
    let jw: M18 = jw.fixed_view::<NV, NV>(0, 0).into_owned();
    a.fixed_view_mut::<NV, NV>(0, 0).copy_from(&(jq + jw * d.dw_dq));
    a.fixed_view_mut::<NV, NV>(0, NV).copy_from(&(jw * d.dw_dv));
    a.fixed_view_mut::<NV, NV>(NV, 0).copy_from(&d.dvn_dq);
    a.fixed_view_mut::<NV, NV>(NV, NV).copy_from(&d.dvn_dv);
    b.fixed_view_mut::<NV, NUM_MOTORS>(0, 0).copy_from(&(jw * d.dw_du));
    b.fixed_view_mut::<NV, NUM_MOTORS>(NV, 0).copy_from(&d.dvn_du);
}

/// One step of `h` from x in `mode` with u held; with `jac`, also A = ∂x'/∂x and B = ∂x'/∂u.
fn trapezoid_euler(
    model: &Model,
    data: &mut A1Data,
    mode: StanceSet,
    x: &State,
    u: &Torques,
    h: f64,
    jac: Option<(&mut TangentMatrix<NDX>, &mut InputMatrix<NDX, NUM_MOTORS>)>,
) -> Result<State, DynamicsError> {
    data.load(x, u);
    let (q, v, tau, dd, _) = data.parts_with_scratch();
    let v_now: SVector<f64, NV> = x.fixed_rows::<NV>(NQ).into_owned();
    let (ddq, derivs) = match jac {
        None => {
            let s = stance_dynamics(model, dd, q, v, tau, mode)?;
            (SVector::<f64, NV>::from_column_slice(s.ddq.as_slice()), None)
        }
        Some(j) => {
            let d = stance_dynamics_derivatives(model, dd, q, v, tau, mode)?;
            let fq = M18::from_fn(|r, c| d.ddq_dq[(r, c)]);
            let fv = M18::from_fn(|r, c| d.ddq_dv[(r, c)]);
            let fu = SMatrix::<f64, NV, NUM_MOTORS>::from_fn(|r, c| d.ddq_dtau[(r, 6 + c)]);
            (SVector::<f64, NV>::from_column_slice(d.ddq.as_slice()), Some((j, fq, fv, fu)))
        }
    };
    let v_next = v_now + ddq * h;
    let w = (v_now + v_next) * (0.5 * h);
    let (x_next, dx) = advance(x, &v_now, &v_next, &w)?;
    if let Some(((a, b), fq, fv, fu)) = derivs {
        let eye = M18::identity();
        let (dvn_dq, dvn_dv, dvn_du) = (fq * h, eye + fv * h, fu * h);
        let hh = 0.5 * h;
        let d = StepDerivatives { dvn_dq, dvn_dv, dvn_du, dw_dq: dvn_dq * hh, dw_dv: (eye + dvn_dv) * hh, dw_du: dvn_du * hh };
        write_jacobians(&dx, &d, a, b);
    }
    Ok(x_next)
}

/// Mean contact force of each foot over one step of the projected model
/// ([`StepModel::ProjectedEuler`] / [`StepModel::ProjectedTrapezoid`]): the plastic projection's
/// impulse over h, world frame, 3 per SDK leg (zero for feet outside `mode`); with `jac`, its
/// Jacobians with respect to x (tangent coordinates) and u. What a cost on stance forces
/// linearises (the simulator's own forces give its value).
#[allow(clippy::too_many_arguments)]
pub fn knot_forces(
    model: &Model,
    contact: FootContact,
    data: &mut A1Data,
    mode: StanceSet,
    x: &State,
    u: &Torques,
    h: f64,
    jac: Option<(&mut SMatrix<f64, 12, NDX>, &mut SMatrix<f64, 12, NUM_MOTORS>)>,
) -> Result<[f64; 12], DynamicsError> {
    let mut f = [0.0; 12];
    if mode.is_empty() {
        if let Some((jx, ju)) = jac {
            jx.fill(0.0);
            ju.fill(0.0);
        }
        return Ok(f);
    }
    data.load(x, u);
    let v_now: V18 = x.fixed_rows::<NV>(NQ).into_owned();
    let (q, v, tau, dd, buf) = data.parts_with_scratch();
    let d = aba_derivatives(model, dd, q, v, tau)?;
    let acc = V18::from_column_slice(d.ddq.as_slice());
    let (fq, fv, fu) = (to_m18(d.ddq_dq), to_m18(d.ddq_dv), B18::from_fn(|r, c| d.minv[(r, 6 + c)]));
    buf.copy_from_slice((v_now + acc * h).as_slice());
    let imp = stance_projection(model, dd, q, buf, mode, contact, true)?;
    for (i, fi) in f.iter_mut().enumerate() {
        *fi = imp.impulse[i] / h;
    }
    if let (Some((jx, ju)), Some(dq), Some(dv)) = (jac, imp.impulse_dq, imp.impulse_dv) {
        let idq = SMatrix::<f64, 12, NV>::from_fn(|r, c| dq[(r, c)]);
        let idv = SMatrix::<f64, 12, NV>::from_fn(|r, c| dv[(r, c)]);
        jx.fixed_view_mut::<12, NV>(0, 0).copy_from(&((idq + idv * fq * h) / h));
        jx.fixed_view_mut::<12, NV>(0, NV).copy_from(&(idv * (M18::identity() + fv * h) / h));
        ju.copy_from(&(idv * fu));
    }
    Ok(f)
}
