//! The A1 as a hybrid system (paper Def. 1, Sec. IV-C), in the shapes a `HybridSystem`
//! implementation (hilqr) needs: state x = (q, v) with tangent δx = (δq, δv) ∈ ℝ²ⁿᵛ (δq through
//! [`crate::integrate`]), input τ (nv; select the joint rows with [`crate::MotorMap`]).
//!
//! - Modes are stance sets; the flow of mode S is F_S(x, τ) = (v, q̈_S(q, v, τ)) from
//!   [`crate::stance_dynamics`]; [`flow_jacobians`] gives D_x F and D_τ F.
//! - Touchdown of foot i from S: guard g = foot height at the contact point (`D_x g = [J_z,i, 0]`),
//!   plastic impact reset into S ∪ {i} (`D_x R = [[I, 0], [∂_q v⁺, ∂v⁺/∂v⁻]]`, analytical);
//!   [`touchdown_saltation`] returns Ξ = D_xR + (f⁺ − D_xR f⁻) D_xg / (D_xg f⁻) (eq. 1 with
//!   D_t g = 0, D_t R = 0). Simultaneous touchdowns are applied one by one in increasing foot
//!   index ([`simultaneous_touchdown_saltation`], paper IV-C).
//! - Liftoff of foot i from S: guard g = λ_z,i (normal force), identity reset into S \ {i};
//!   [`liftoff_saltation`] returns Ξ = I + (f⁺ − f⁻) D_xg / (D_xg f⁻) and the input term Ξ_τ
//!   (both reduce to I and 0 where λ_z,i = 0 exactly, since q̈ is then continuous).
//! - A discrete step ([`step`], [`step_derivatives`]) is semi-implicit Euler:
//!   v' = v + h q̈_S, q' = q ⊕ h v'. [`event_step_derivatives`] linearises a step with one event
//!   at fraction σ of the step either as the paper does (eq. 27-28, event at the end:
//!   A = Ξ A_pre(Δ)) or exactly (A = A_post(Δ − σΔ) Ξ A_pre(σΔ), B with Ξ_τ), matching hilqr's
//!   `StepLinearization::{EventAtEnd, Exact}`.

use crate::algorithm::contact::{stance_dynamics, StanceSet};
use crate::algorithm::contact_derivatives::{impact_map_derivatives, stance_dynamics_derivatives};
use crate::configuration::{check_q, check_v, integrate};
use crate::data::Data;
use crate::derivative_data::HybridWorkspace;
use crate::error::{check_len, DynamicsError};
use crate::lie::{exp6, jexp6};
use crate::model::Model;
use crate::scalar::{cst, Scalar};
use crate::algorithm::dense::gemm;
use crate::spatial::Motion;
use nalgebra::{DMatrix, DVector, Vector3};

/// An event inside a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Foot `i` touches down (plastic impact), joining the stance set.
    Touchdown(usize),
    /// Foot `i` lifts off (its normal force reaches zero), leaving the stance set.
    Liftoff(usize),
}

impl Event {
    /// The stance set after the event.
    pub fn post_stance(self, pre: StanceSet) -> StanceSet {
        match self {
            Event::Touchdown(i) => pre.with(i),
            Event::Liftoff(i) => StanceSet(pre.0 & !(1u32 << i)),
        }
    }
}

/// Where a step with an event is linearised (hilqr's `StepLinearization`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventPlacement {
    /// The paper's eq. 27-28: the pre-event flow Jacobian over the whole step, then Ξ.
    AtEnd,
    /// The exact composition A_post(Δ − τ)·Ξ·A_pre(τ), with the input term Ξ_τ.
    Exact,
}

/// Runs `f` with the hybrid workspace moved out of `data` (so both can be borrowed mutably).
fn with_hybrid<T: Scalar, R>(
    data: &mut Data<T>,
    f: impl FnOnce(&mut Data<T>, &mut HybridWorkspace<T>) -> Result<R, DynamicsError>,
) -> Result<R, DynamicsError> {
    let mut hy = std::mem::take(&mut data.hybrid);
    let r = f(data, &mut hy);
    data.hybrid = hy;
    r
}

/// Jacobians of `q ⊕ w` (len nq, nv) with respect to q (tangent space) and w, written into `jq`
/// and `jw` (nv × nv): the base blocks are `Ad(exp(w)⁻¹)` and `Jexp6(w)`, the joint blocks identity
/// (Pinocchio's `dIntegrate`).
pub fn integrate_jacobians<T: Scalar>(
    model: &Model<T>,
    q: &DVector<T>,
    w: &DVector<T>,
    jq: &mut DMatrix<T>,
    jw: &mut DMatrix<T>,
) -> Result<(), DynamicsError> {
    check_q(model, q)?;
    check_v(model, "w", w)?;
    let nv = model.nv;
    for (m, what) in [(&*jq, "jq"), (&*jw, "jw")] {
        check_len(what, nv * nv, m.nrows() * m.ncols())?;
        check_len(what, nv, m.nrows())?;
    }
    let xi = Motion::new(Vector3::new(w[0], w[1], w[2]), Vector3::new(w[3], w[4], w[5]));
    jq.fill_with_identity();
    jw.fill_with_identity();
    jq.fixed_view_mut::<6, 6>(0, 0).copy_from(&exp6(&xi).inverse().motion_matrix());
    jw.fixed_view_mut::<6, 6>(0, 0).copy_from(&jexp6(&xi));
    Ok(())
}

/// Flow Jacobians of mode `stance` at (q, v, τ): `data.hybrid.flow_dx` = D_x F =
/// [[0, I], [∂q̈/∂q, ∂q̈/∂v]] (2nv × 2nv) and `data.hybrid.flow_dtau` = D_τ F = [[0], [∂q̈/∂τ]]
/// (2nv × nv), tangent coordinates (what `HybridSystem::flow_jacobians` returns).
pub fn flow_jacobians<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
) -> Result<(), DynamicsError> {
    stance_dynamics_derivatives(model, data, q, v, tau, stance)?;
    let nv = model.nv;
    let (cd, hy) = (&data.contact_derivatives, &mut data.hybrid);
    hy.flow_dx.fill(T::zero());
    hy.flow_dx.view_mut((0, nv), (nv, nv)).fill_with_identity();
    hy.flow_dx.view_mut((nv, 0), (nv, nv)).copy_from(&cd.ddq_dq);
    hy.flow_dx.view_mut((nv, nv), (nv, nv)).copy_from(&cd.ddq_dv);
    hy.flow_dtau.fill(T::zero());
    hy.flow_dtau.view_mut((nv, 0), (nv, nv)).copy_from(&cd.ddq_dtau);
    Ok(())
}

/// The touchdown saltation matrix Ξ (2nv × 2nv) of foot `foot` at the pre-impact state
/// (q, v⁻) under τ, from stance set `stance` (which must not contain `foot`) into
/// `stance ∪ {foot}`. Returns `data.hybrid.saltation`; also fills `data.hybrid.{reset_dx,
/// guard_dx, f_minus, f_plus, v_plus}` (`saltation_dtau` and `guard_dtau` are zero: the guard
/// and the reset do not depend on τ). Errors with [`DynamicsError::NonTransversalEvent`] unless
/// the foot approaches the ground (`J_z v⁻ < 0`).
pub fn touchdown_saltation<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    foot: usize,
) -> Result<&'d DMatrix<T>, DynamicsError> {
    with_hybrid(data, |data, hy| {
        touchdown_into(model, data, hy, q, v_minus, tau, stance, foot, true)?;
        hy.saltation.copy_from(&hy.m6);
        Ok(())
    })?;
    Ok(&data.hybrid.saltation)
}

/// Ξ of touchdown into `hy.m6` (or D_xR when `transversal_required` is false and the foot does
/// not approach the ground).
#[allow(clippy::too_many_arguments)]
fn touchdown_into<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    hy: &mut HybridWorkspace<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    foot: usize,
    transversal_required: bool,
) -> Result<(), DynamicsError> {
    check_v(model, "v_minus", v_minus)?;
    if foot >= model.nfeet() || stance.contains(foot) {
        return Err(DynamicsError::BadTransition(foot));
    }
    let nv = model.nv;
    let ddq = stance_dynamics(model, data, q, v_minus, tau, stance)?.ddq;
    hy.f_minus.rows_mut(0, nv).copy_from(v_minus);
    hy.f_minus.rows_mut(nv, nv).copy_from(ddq);
    hy.guard_dx.fill(T::zero());
    for j in 0..nv {
        hy.guard_dx[j] = data.feet.jacobian[(3 * foot + 2, j)];
    }
    hy.guard_dtau.fill(T::zero());
    hy.saltation_dtau.fill(T::zero());
    let rate = hy.guard_dx.dot(&hy.f_minus);
    // Checked before the impact derivatives (the expensive part): a grazing or departing foot
    // exits early.
    let transversal = rate < -cst::<T>(1e-9);
    if transversal_required && !transversal {
        return Err(DynamicsError::NonTransversalEvent);
    }
    let post = stance.with(foot);
    let d = impact_map_derivatives(model, data, q, v_minus, post)?;
    hy.v_plus.copy_from(d.v_plus);
    let r = &mut hy.reset_dx;
    r.fill(T::zero());
    r.view_mut((0, 0), (nv, nv)).fill_with_identity();
    r.view_mut((nv, 0), (nv, nv)).copy_from(d.v_plus_dq);
    r.view_mut((nv, nv), (nv, nv)).copy_from(d.v_plus_dv);
    let ddq_plus = stance_dynamics(model, data, q, &hy.v_plus, tau, post)?.ddq;
    hy.f_plus.rows_mut(0, nv).copy_from(&hy.v_plus);
    hy.f_plus.rows_mut(nv, nv).copy_from(ddq_plus);
    hy.m6.copy_from(&hy.reset_dx);
    if !transversal {
        return Ok(());
    }
    // jump = f⁺ − D_xR f⁻; Ξ = D_xR + jump D_xg / (D_xg f⁻).
    hy.x2.copy_from(&hy.f_plus);
    hy.x2.gemv(-T::one(), &hy.reset_dx, &hy.f_minus, T::one());
    hy.m6.ger(T::one() / rate, &hy.x2, &hy.guard_dx, T::one());
    Ok(())
}

/// Simultaneous touchdown of every foot of `feet` (none in `stance`) at (q, v⁻): the impacts are
/// applied one by one in increasing foot index (paper IV-C), Ξ = Ξ_last ⋯ Ξ_first, each at the
/// velocity left by the previous impacts and with the stance set grown by the previous feet.
/// A foot that no longer approaches the ground after the earlier impacts contributes its D_x R
/// only. Returns `data.hybrid.saltation`; `data.hybrid.v_plus` holds the final velocity.
pub fn simultaneous_touchdown_saltation<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v_minus: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    feet: StanceSet,
) -> Result<&'d DMatrix<T>, DynamicsError> {
    feet.check(model)?;
    if feet.0 & stance.0 != 0 || feet.is_empty() {
        return Err(DynamicsError::BadStance(feet.0));
    }
    with_hybrid(data, |data, hy| {
        hy.saltation.fill_with_identity();
        hy.v_mid.copy_from(v_minus);
        let mut cur = stance;
        let mut first = true;
        for f in 0..model.nfeet() {
            if !feet.contains(f) {
                continue;
            }
            // The first foot must cross transversally; later ones may already be at rest.
            let vm = std::mem::take(&mut hy.v_mid);
            let r = touchdown_into(model, data, hy, q, &vm, tau, cur, f, first);
            hy.v_mid = vm;
            r?;
            first = false;
            gemm(&mut hy.m6b, T::one(), &hy.m6, &hy.saltation, T::zero());
            std::mem::swap(&mut hy.saltation, &mut hy.m6b);
            hy.v_mid.copy_from(&hy.v_plus);
            cur = cur.with(f);
        }
        Ok(())
    })?;
    Ok(&data.hybrid.saltation)
}

/// The liftoff saltation matrix Ξ (2nv × 2nv) of foot `foot` (in `stance`) at (q, v) under τ,
/// into `stance \ {foot}`: guard g = λ_z of the foot, identity reset. Returns
/// `data.hybrid.saltation`; `data.hybrid.saltation_dtau` holds Ξ_τ = (f⁺ − f⁻) D_τ g / ġ (the
/// guard depends on τ), `guard_dx`/`guard_dtau` the guard Jacobians, `f_minus`/`f_plus` the flows.
/// Errors with [`DynamicsError::NonTransversalEvent`] unless the normal force decreases.
pub fn liftoff_saltation<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    foot: usize,
) -> Result<&'d DMatrix<T>, DynamicsError> {
    with_hybrid(data, |data, hy| {
        liftoff_into(model, data, hy, q, v, tau, stance, foot)?;
        hy.saltation.copy_from(&hy.m6);
        Ok(())
    })?;
    Ok(&data.hybrid.saltation)
}

/// Ξ of liftoff into `hy.m6`, Ξ_τ into `hy.saltation_dtau`.
#[allow(clippy::too_many_arguments)]
fn liftoff_into<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    hy: &mut HybridWorkspace<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    foot: usize,
) -> Result<(), DynamicsError> {
    check_v(model, "v", v)?;
    if foot >= model.nfeet() || !stance.contains(foot) {
        return Err(DynamicsError::BadTransition(foot));
    }
    let nv = model.nv;
    let d = stance_dynamics_derivatives(model, data, q, v, tau, stance)?;
    let row = 3 * foot + 2;
    for j in 0..nv {
        hy.guard_dx[j] = d.force_dq[(row, j)];
        hy.guard_dx[nv + j] = d.force_dv[(row, j)];
        hy.guard_dtau[j] = d.force_dtau[(row, j)];
    }
    hy.f_minus.rows_mut(0, nv).copy_from(v);
    hy.f_minus.rows_mut(nv, nv).copy_from(d.ddq);
    let rate = hy.guard_dx.dot(&hy.f_minus);
    // Before the post-event dynamics: a non-transversal liftoff exits early.
    if rate >= -cst::<T>(1e-12) {
        return Err(DynamicsError::NonTransversalEvent);
    }
    let post = Event::Liftoff(foot).post_stance(stance);
    let ddq_plus = stance_dynamics(model, data, q, v, tau, post)?.ddq;
    hy.f_plus.rows_mut(0, nv).copy_from(v);
    hy.f_plus.rows_mut(nv, nv).copy_from(ddq_plus);
    hy.v_plus.copy_from(v);
    hy.reset_dx.fill_with_identity();
    hy.x2.copy_from(&hy.f_plus);
    hy.x2 -= &hy.f_minus;
    hy.m6.fill_with_identity();
    hy.m6.ger(T::one() / rate, &hy.x2, &hy.guard_dx, T::zero() + T::one());
    hy.saltation_dtau.fill(T::zero());
    hy.saltation_dtau.ger(T::one() / rate, &hy.x2, &hy.guard_dtau, T::one());
    Ok(())
}

/// One semi-implicit Euler step of mode `stance` over `h` (v' = v + h q̈, q' = q ⊕ h v'):
/// results in `data.hybrid.{q_next, v_next}`.
pub fn step<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    h: T,
) -> Result<(), DynamicsError> {
    stance_dynamics(model, data, q, v, tau, stance)?;
    let hy = &mut data.hybrid;
    hy.v_next.copy_from(v);
    hy.v_next.axpy(h, &data.contact.ddq, T::one());
    hy.w.copy_from(&hy.v_next);
    hy.w *= h;
    integrate(model, q, &hy.w, &mut hy.q_next)
}

/// [`step`] with its Jacobians: `data.hybrid.step_a` = ∂x'/∂x (2nv × 2nv) and
/// `data.hybrid.step_b` = ∂x'/∂τ (2nv × nv), tangent coordinates.
pub fn step_derivatives<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    h: T,
) -> Result<(), DynamicsError> {
    with_hybrid(data, |data, hy| {
        let (mut a, mut b) = (std::mem::take(&mut hy.step_a), std::mem::take(&mut hy.step_b));
        let (mut qn, mut vn) = (std::mem::take(&mut hy.q_next), std::mem::take(&mut hy.v_next));
        let r = euler_step(model, data, hy, q, v, tau, stance, h, &mut a, &mut b, &mut qn, &mut vn);
        hy.step_a = a;
        hy.step_b = b;
        hy.q_next = qn;
        hy.v_next = vn;
        r
    })
}

/// The semi-implicit Euler step and its Jacobians into the given buffers.
#[allow(clippy::too_many_arguments)]
fn euler_step<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    hy: &mut HybridWorkspace<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    h: T,
    a: &mut DMatrix<T>,
    b: &mut DMatrix<T>,
    q_out: &mut DVector<T>,
    v_out: &mut DVector<T>,
) -> Result<(), DynamicsError> {
    let nv = model.nv;
    let d = stance_dynamics_derivatives(model, data, q, v, tau, stance)?;
    v_out.copy_from(v);
    v_out.axpy(h, d.ddq, T::one());
    hy.w.copy_from(v_out);
    hy.w *= h;
    integrate(model, q, &hy.w, q_out)?;
    integrate_jacobians(model, q, &hy.w, &mut hy.jq, &mut hy.jv)?;
    // Bottom rows: dv'/dq = h ∂q̈/∂q, dv'/dv = I + h ∂q̈/∂v, dv'/dτ = h ∂q̈/∂τ.
    {
        let mut bl = a.view_mut((nv, 0), (nv, nv));
        bl.copy_from(d.ddq_dq);
        bl *= h;
        let mut br = a.view_mut((nv, nv), (nv, nv));
        br.copy_from(d.ddq_dv);
        br *= h;
        for i in 0..nv {
            br[(i, i)] += T::one();
        }
        let mut bb = b.view_mut((nv, 0), (nv, nv));
        bb.copy_from(d.ddq_dtau);
        bb *= h;
    }
    // Top rows: dq' = Jq δq + Jw h dv'.
    let (mut top, bottom) = a.rows_range_pair_mut(0..nv, nv..2 * nv);
    top.copy_from(&bottom);
    gemm(&mut top.columns_mut(0, nv), h, &hy.jv, &bottom.columns(0, nv), T::zero());
    let mut tl = top.columns_mut(0, nv);
    tl += &hy.jq;
    gemm(&mut top.columns_mut(nv, nv), h, &hy.jv, &bottom.columns(nv, nv), T::zero());
    let (mut bt, bbot) = b.rows_range_pair_mut(0..nv, nv..2 * nv);
    gemm(&mut bt, h, &hy.jv, &bbot, T::zero());
    Ok(())
}

/// Linearises one step of `h` from (q, v) in mode `stance` with `event` at `fraction` ∈ [0, 1] of
/// the step (the event time τ = fraction·h from the rollout), either as the paper does
/// ([`EventPlacement::AtEnd`]: A = Ξ A_pre(h), B = Ξ B_pre(h)) or exactly
/// ([`EventPlacement::Exact`]: A = A_post(h − τ) Ξ A_pre(τ), B = A_post(h − τ)(Ξ B_pre(τ) + Ξ_τ) +
/// B_post(h − τ)), Ξ at the pre-event state x(τ). Results in `data.hybrid.{step_a, step_b}`;
/// `data.hybrid.{q_next, v_next}` hold the event-driven end state (pre flow over τ, reset, post
/// flow over h − τ) and `data.hybrid.saltation` the Ξ used.
#[allow(clippy::too_many_arguments)]
pub fn event_step_derivatives<T: Scalar>(
    model: &Model<T>,
    data: &mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    tau: &DVector<T>,
    stance: StanceSet,
    h: T,
    event: Event,
    fraction: T,
    placement: EventPlacement,
) -> Result<(), DynamicsError> {
    let frac = fraction.clamp(T::zero(), T::one());
    let t_event = h * frac;
    let post = event.post_stance(stance);
    with_hybrid(data, |data, hy| {
        let mut a = std::mem::take(&mut hy.step_a);
        let mut b = std::mem::take(&mut hy.step_b);
        let (mut a_pre, mut b_pre) = (std::mem::take(&mut hy.a_pre), std::mem::take(&mut hy.b_pre));
        let (mut qm, mut vm) = (std::mem::take(&mut hy.q_mid), std::mem::take(&mut hy.v_mid));
        let (mut qn, mut vn) = (std::mem::take(&mut hy.q_next), std::mem::take(&mut hy.v_next));
        let r = (|| {
            // Pre-event flow to the event state x⁻ = x(τ).
            euler_step(model, data, hy, q, v, tau, stance, t_event, &mut a_pre, &mut b_pre, &mut qm, &mut vm)?;
            match event {
                Event::Touchdown(i) => touchdown_into(model, data, hy, &qm, &vm, tau, stance, i, true)?,
                Event::Liftoff(i) => liftoff_into(model, data, hy, &qm, &vm, tau, stance, i)?,
            }
            hy.saltation.copy_from(&hy.m6);
            // Post-event flow from x⁺ = (q(τ), v⁺) over h − τ: A_post into hy.m6, B_post into hy.mu.
            let (mut a_post, mut b_post) = (std::mem::take(&mut hy.m6), std::mem::take(&mut hy.mu));
            let vp = std::mem::take(&mut hy.v_plus);
            let rr = euler_step(model, data, hy, &qm, &vp, tau, post, h - t_event, &mut a_post, &mut b_post, &mut qn, &mut vn);
            hy.v_plus = vp;
            let rr = rr.map(|_| {
                match placement {
                    EventPlacement::AtEnd => {
                        euler_step(model, data, hy, q, v, tau, stance, h, &mut a_pre, &mut b_pre, &mut qm, &mut vm)?;
                        gemm(&mut a, T::one(), &hy.saltation, &a_pre, T::zero());
                        gemm(&mut b, T::one(), &hy.saltation, &b_pre, T::zero());
                    }
                    EventPlacement::Exact => {
                        gemm(&mut hy.m6b, T::one(), &hy.saltation, &a_pre, T::zero());
                        gemm(&mut a, T::one(), &a_post, &hy.m6b, T::zero());
                        hy.mu2.copy_from(&hy.saltation_dtau);
                        gemm(&mut hy.mu2, T::one(), &hy.saltation, &b_pre, T::one());
                        b.copy_from(&b_post);
                        gemm(&mut b, T::one(), &a_post, &hy.mu2, T::one());
                    }
                }
                Ok::<(), DynamicsError>(())
            });
            hy.m6 = a_post;
            hy.mu = b_post;
            rr?
        })();
        hy.step_a = a;
        hy.step_b = b;
        hy.a_pre = a_pre;
        hy.b_pre = b_pre;
        hy.q_mid = qm;
        hy.v_mid = vm;
        hy.q_next = qn;
        hy.v_next = vn;
        r
    })
}
