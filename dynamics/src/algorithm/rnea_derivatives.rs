//! Analytical derivatives of RNEA (Carpentier & Mansard, RSS 2018), in the world frame.
//!
//! Forward pass: world placements, motion-subspace columns `S_j` (world), body twists `v_i` and
//! accelerations `a_i` (gravity folded in, world); per body the world inertia `I_i`, the wrench
//! `f_i = I_i a_i + v_i ×* I_i v_i` and the operator `B_i = v_i ×* I_i − I_i v_i× + H(I_i v_i)`
//! (with `H(h) u = u ×* h`). Backward pass: composites `Ic`, `Bc` and `F` are plain sums in the
//! world frame. Then, with `λ(j)` the parent body of dof j and
//! `β_j = S_j × v_λ`, `α_j = S_j × a_λ − β_j × v_λ`, `γ_j = v_λ × S_j + v_{b(j)} × S_j`:
//! - `∂τ_i/∂q_j = −(Ic S_i)·α_j − (Bcᵀ S_i)·β_j` and `∂τ_i/∂v_j = (Bcᵀ S_i)·S_j + (Ic S_i)·γ_j`
//!   for j an ancestor dof of i (or a dof of the same body), composites of i's body;
//! - `∂τ_i/∂q_j = S_i·(S_j ×* F − Ic α_j − Bc β_j)` and `∂τ_i/∂v_j = S_i·(Bc S_j + Ic γ_j)` for j a
//!   descendant, composites of j's body.
//!
//! The derivation: a perturbation of dof j moves its whole subtree rigidly by the world motion
//! `S_j δ`, except the parent-side twist and acceleration `v_λ`, `a_λ` (α and β are those
//! corrections); `(m × S)·F + S·(m ×* F) = 0` removes the rigid part for ancestors.
//!
//! The passes are split in two: `velocity_pass` (everything independent of the acceleration,
//! including ∂τ/∂v and M) and `acceleration_pass` (wrenches, τ, ∂τ/∂q), so that forward-dynamics
//! derivatives can take M and b from the first half before q̈ is known.

use crate::configuration::{base_placement, check_q, check_v, joint_local_placement};
use crate::data::{Data, Kinematics};
use crate::derivative_data::DerivativeWorkspace;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{skew, Inertia, Motion};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};

/// The results of [`rnea_derivatives`] (references into `data.derivatives`).
#[derive(Debug)]
pub struct RneaDerivatives<'d, T: Scalar> {
    /// τ = RNEA(q, v, a), len nv.
    pub tau: &'d DVector<T>,
    /// ∂τ/∂q in the tangent space (column j: δq = e_j through `integrate`), nv × nv.
    pub dtau_dq: &'d DMatrix<T>,
    /// ∂τ/∂v, nv × nv.
    pub dtau_dv: &'d DMatrix<T>,
    /// ∂τ/∂a = M(q), nv × nv (both triangles, armature included).
    pub dtau_da: &'d DMatrix<T>,
}

/// Derivatives of inverse dynamics τ = RNEA(q, v, a) (lengths nq, nv, nv) with respect to q
/// (tangent space), v and a, as Pinocchio's `computeRNEADerivatives`.
///
/// Results in `data.derivatives.{tau, dtau_dq, dtau_dv, dtau_da}`; also fills
/// `data.kinematics.{local, world}` and the world-frame kinematics of `data.derivatives`.
pub fn rnea_derivatives<'d, T: Scalar>(
    model: &Model<T>,
    data: &'d mut Data<T>,
    q: &DVector<T>,
    v: &DVector<T>,
    a: &DVector<T>,
) -> Result<RneaDerivatives<'d, T>, DynamicsError> {
    data.check(model)?;
    check_v(model, "v", v)?;
    rnea_derivatives_core(model, &mut data.kinematics, &mut data.derivatives, q, Some(v), a, true)?;
    let d = &data.derivatives;
    Ok(RneaDerivatives {
        tau: &d.tau,
        dtau_dq: &d.dtau_dq,
        dtau_dv: &d.dtau_dv,
        dtau_da: &d.dtau_da,
    })
}

/// Body of velocity index `i`.
#[inline(always)]
pub(crate) fn body_of_dof(i: usize) -> usize {
    if i < 6 {
        0
    } else {
        i - 5
    }
}

#[inline(always)]
fn mv<T: Scalar>(x: &Vector6<T>) -> Motion<T> {
    Motion::from_vector(x)
}

/// `B = v ×* I − I v× + H(I v)` of one body from its world inertia and twist, built from 3×3 blocks.
#[inline(always)]
fn rate_operator<T: Scalar>(y: &Inertia<T>, v: &Motion<T>) -> Matrix6<T> {
    let m = y.mass;
    let c = y.com;
    let w = &v.angular;
    // İ: the COM moves with v_o + ω × c, the rotational inertia turns with ω.
    let cdot = v.linear + w.cross(&c);
    let wx = skew(w);
    let ic_dot = wx * y.rotational - y.rotational * wx;
    let (cx, cdx) = (skew(&c), skew(&cdot));
    let h = y.mul_motion(v);
    let (hl, ha) = (skew(&h.linear), skew(&h.angular));
    let mcd = cdx * m;
    let top_right = -mcd - hl;
    let bottom_left = mcd - hl;
    let bottom_right: Matrix3<T> = ic_dot - (cdx * cx + cx * cdx) * m - ha;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&top_right);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&bottom_left);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&bottom_right);
    out
}

/// The RNEA derivative passes. `v = None` means zero velocity; `gravity = false` drops gravity
/// (then `dtau_da · a` and `dtau_dq` are those of `M(q) a`, what the impact derivatives need).
#[allow(clippy::too_many_arguments)]
pub(crate) fn rnea_derivatives_core<T: Scalar>(
    model: &Model<T>,
    kin: &mut Kinematics<T>,
    ws: &mut DerivativeWorkspace<T>,
    q: &DVector<T>,
    v: Option<&DVector<T>>,
    a: &DVector<T>,
    gravity: bool,
) -> Result<(), DynamicsError> {
    check_q(model, q)?;
    check_v(model, "a", a)?;
    velocity_pass(model, kin, ws, q, v)?;
    acceleration_pass(model, kin, ws, v, a, gravity, true);
    Ok(())
}

/// The acceleration-independent half: placements, world motion subspaces, twists, composite
/// inertias and rate operators, the per-dof `p, q, β, γ, hv`, and all of ∂τ/∂v and ∂τ/∂a = M
/// (neither depends on a). [`aba_derivatives`](crate::aba_derivatives) runs it once, takes M from
/// it, and only then knows the acceleration for [`acceleration_pass`].
pub(crate) fn velocity_pass<T: Scalar>(
    model: &Model<T>,
    kin: &mut Kinematics<T>,
    ws: &mut DerivativeWorkspace<T>,
    q: &DVector<T>,
    v: Option<&DVector<T>>,
) -> Result<(), DynamicsError> {
    check_q(model, q)?;
    if ws.velocity.len() != model.nbodies() || ws.tau.len() != model.nv {
        return Err(DynamicsError::DataMismatch);
    }
    let nb = model.nbodies();
    let nv = model.nv;
    let zero = T::zero();
    let qd = |i: usize| v.map_or(zero, |v| v[i]);

    // Forward pass.
    let base = base_placement(q)?;
    kin.local[0] = base;
    kin.world[0] = base;
    let vb = Motion::new(
        Vector3::new(qd(0), qd(1), qd(2)),
        Vector3::new(qd(3), qd(4), qd(5)),
    );
    ws.velocity[0] = base.act_motion(&vb);
    let x0 = base.motion_matrix();
    for k in 0..6 {
        ws.motion_subspace[k] = x0.column(k).into_owned();
        ws.parent_velocity[k] = Motion::zero();
    }
    body_terms(model, kin, ws, 0);
    for k in 1..nb {
        let p = model.parent[k];
        let m = joint_local_placement(model, k, q[Model::<T>::q_index(k)]);
        kin.local[k] = m;
        let w = kin.world[p] * m;
        kin.world[k] = w;
        let iv = Model::<T>::v_index(k);
        let ang = w.rotation * model.joint_axis[k];
        let s = Motion::new(w.translation.cross(&ang), ang);
        let vp = ws.velocity[p];
        ws.velocity[k] = vp + s * qd(iv);
        ws.motion_subspace[iv] = s.to_vector();
        ws.parent_velocity[iv] = vp;
        body_terms(model, kin, ws, k);
    }

    // Backward pass: composites are plain sums in the world frame.
    for k in (1..nb).rev() {
        let p = model.parent[k];
        let (ic, bc) = (ws.composite_inertia[k], ws.composite_rate[k]);
        ws.composite_inertia[p] += ic;
        ws.composite_rate[p] += bc;
    }

    // Per-dof vectors.
    for i in 0..nv {
        let b = body_of_dof(i);
        let s = ws.motion_subspace[i];
        let sm = mv(&s);
        let vl = ws.parent_velocity[i];
        let beta = sm.cross(&vl);
        let gamma = vl.cross(&sm) + ws.velocity[b].cross(&sm);
        let (ic, bc) = (&ws.composite_inertia[b], &ws.composite_rate[b]);
        let (beta, gamma) = (beta.to_vector(), gamma.to_vector());
        ws.p[i] = ic * s;
        ws.q[i] = bc.tr_mul(&s);
        ws.hv[i] = bc * s + ic * gamma;
        ws.beta[i] = beta;
        ws.gamma[i] = gamma;
    }

    // Entries: (i, j) with j an ancestor dof of i (or the same body), and the transposed position.
    let (dv, da) = (&mut ws.dtau_dv, &mut ws.dtau_da);
    dv.fill(zero);
    da.fill(zero);
    for i in 0..6 {
        for j in 0..6 {
            dv[(i, j)] = ws.q[i].dot(&ws.motion_subspace[j]) + ws.p[i].dot(&ws.gamma[j]);
            da[(i, j)] = ws.p[i].dot(&ws.motion_subspace[j]);
        }
    }
    for i in 6..nv {
        let mut j = i;
        loop {
            let (pi, qi) = (&ws.p[i], &ws.q[i]);
            dv[(i, j)] = qi.dot(&ws.motion_subspace[j]) + pi.dot(&ws.gamma[j]);
            let mij = pi.dot(&ws.motion_subspace[j]);
            da[(i, j)] = mij;
            if j != i {
                dv[(j, i)] = ws.motion_subspace[j].dot(&ws.hv[i]);
                da[(j, i)] = mij;
            }
            j = model.dof_parent[j];
            if j == usize::MAX {
                break;
            }
        }
        da[(i, i)] += model.armature[i];
    }
    Ok(())
}

/// The acceleration-dependent half, after [`velocity_pass`] with the same q and v (`a` len nv,
/// checked by the caller): accelerations, body wrenches and their composites, τ, and — with
/// `with_dq` — the per-dof `α, g` and ∂τ/∂q. Without `with_dq` it is just RNEA on the cached
/// kinematics (what [`aba_derivatives`](crate::aba_derivatives) uses for b = τ(q, v, 0)).
pub(crate) fn acceleration_pass<T: Scalar>(
    model: &Model<T>,
    kin: &Kinematics<T>,
    ws: &mut DerivativeWorkspace<T>,
    v: Option<&DVector<T>>,
    a: &DVector<T>,
    gravity: bool,
    with_dq: bool,
) {
    let nb = model.nbodies();
    let nv = model.nv;
    let zero = T::zero();
    let qd = |i: usize| v.map_or(zero, |v| v[i]);
    let g = if gravity {
        Motion::new(model.gravity, Vector3::zeros())
    } else {
        Motion::zero()
    };

    // Forward pass.
    let ab = Motion::new(Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]));
    let a0 = kin.world[0].act_motion(&ab) - g;
    ws.acceleration_gf[0] = a0;
    for k in 0..6 {
        ws.parent_acceleration_gf[k] = -g;
    }
    body_wrench(ws, 0);
    for k in 1..nb {
        let p = model.parent[k];
        let iv = Model::<T>::v_index(k);
        let s = mv(&ws.motion_subspace[iv]);
        let (vk, ap) = (ws.velocity[k], ws.acceleration_gf[p]);
        ws.acceleration_gf[k] = ap + s * a[iv] + vk.cross(&s) * qd(iv);
        ws.parent_acceleration_gf[iv] = ap;
        body_wrench(ws, k);
    }

    // Backward pass.
    for k in (1..nb).rev() {
        let f = ws.force[k];
        ws.force[model.parent[k]] += f;
    }

    // Per-dof vectors.
    for i in 0..nv {
        let b = body_of_dof(i);
        let s = ws.motion_subspace[i];
        ws.tau[i] = s.dot(&ws.force[b].to_vector()) + model.armature[i] * a[i];
        if !with_dq {
            continue;
        }
        let sm = mv(&s);
        let (vl, al) = (ws.parent_velocity[i], ws.parent_acceleration_gf[i]);
        let beta = mv(&ws.beta[i]);
        let alpha = (sm.cross(&al) - beta.cross(&vl)).to_vector();
        let (ic, bc) = (&ws.composite_inertia[b], &ws.composite_rate[b]);
        ws.g[i] = sm.cross_force(&ws.force[b]).to_vector() - ic * alpha - bc * ws.beta[i];
        ws.alpha[i] = alpha;
    }
    if !with_dq {
        return;
    }

    // Entries of ∂τ/∂q, as in [`velocity_pass`].
    let dq = &mut ws.dtau_dq;
    dq.fill(zero);
    for i in 0..6 {
        for j in 0..6 {
            dq[(i, j)] = -(ws.p[i].dot(&ws.alpha[j]) + ws.q[i].dot(&ws.beta[j]));
        }
    }
    for i in 6..nv {
        let mut j = i;
        loop {
            let (pi, qi) = (&ws.p[i], &ws.q[i]);
            dq[(i, j)] = -(pi.dot(&ws.alpha[j]) + qi.dot(&ws.beta[j]));
            if j != i {
                dq[(j, i)] = ws.motion_subspace[j].dot(&ws.g[i]);
            }
            j = model.dof_parent[j];
            if j == usize::MAX {
                break;
            }
        }
    }
}

/// Wrench of body `k`: `f = I a + v ×* I v` (the second term cached by [`velocity_pass`]).
#[inline(always)]
fn body_wrench<T: Scalar>(ws: &mut DerivativeWorkspace<T>, k: usize) {
    let y = &ws.body_inertia_world[k];
    ws.force[k] = y.mul_motion(&ws.acceleration_gf[k]) + ws.velocity_wrench[k];
}

/// World inertia, velocity-product wrench and rate operator of body `k` (composites start from
/// them).
#[inline(always)]
fn body_terms<T: Scalar>(
    model: &Model<T>,
    kin: &Kinematics<T>,
    ws: &mut DerivativeWorkspace<T>,
    k: usize,
) {
    let y = kin.world[k].act_inertia(&model.body_inertia[k]);
    let vk = ws.velocity[k];
    ws.velocity_wrench[k] = vk.cross_force(&y.mul_motion(&vk));
    ws.body_inertia_world[k] = y;
    ws.composite_inertia[k] = y.to_matrix();
    ws.composite_rate[k] = rate_operator(&y, &vk);
}
