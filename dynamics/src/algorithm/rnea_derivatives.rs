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

use crate::configuration::{base_placement, check_q, check_v, joint_local_placement};
use crate::data::{Data, Kinematics};
use crate::derivative_data::DerivativeWorkspace;
use crate::error::DynamicsError;
use crate::model::Model;
use crate::scalar::Scalar;
use crate::spatial::{skew, Force, Inertia, Motion};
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
    if ws.velocity.len() != model.nbodies() || ws.tau.len() != model.nv {
        return Err(DynamicsError::DataMismatch);
    }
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
    let base = base_placement(q)?;
    kin.local[0] = base;
    kin.world[0] = base;
    let vb = Motion::new(
        Vector3::new(qd(0), qd(1), qd(2)),
        Vector3::new(qd(3), qd(4), qd(5)),
    );
    let ab = Motion::new(Vector3::new(a[0], a[1], a[2]), Vector3::new(a[3], a[4], a[5]));
    let v0 = base.act_motion(&vb);
    let a0 = base.act_motion(&ab) - g;
    ws.velocity[0] = v0;
    ws.acceleration_gf[0] = a0;
    let x0 = base.motion_matrix();
    for k in 0..6 {
        ws.motion_subspace[k] = x0.column(k).into_owned();
        ws.parent_velocity[k] = Motion::zero();
        ws.parent_acceleration_gf[k] = -g;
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
        let (vp, ap) = (ws.velocity[p], ws.acceleration_gf[p]);
        let vk = vp + s * qd(iv);
        let ak = ap + s * a[iv] + vk.cross(&s) * qd(iv);
        ws.velocity[k] = vk;
        ws.acceleration_gf[k] = ak;
        ws.motion_subspace[iv] = s.to_vector();
        ws.parent_velocity[iv] = vp;
        ws.parent_acceleration_gf[iv] = ap;
        body_terms(model, kin, ws, k);
    }

    // Backward pass: composites are plain sums in the world frame.
    for k in (1..nb).rev() {
        let p = model.parent[k];
        let (ic, bc, f) = (ws.composite_inertia[k], ws.composite_rate[k], ws.force[k]);
        ws.composite_inertia[p] += ic;
        ws.composite_rate[p] += bc;
        ws.force[p] += f;
    }

    // Per-dof vectors.
    for i in 0..nv {
        let b = body_of_dof(i);
        let s = ws.motion_subspace[i];
        let sm = mv(&s);
        let (vl, al) = (ws.parent_velocity[i], ws.parent_acceleration_gf[i]);
        let beta = sm.cross(&vl);
        let alpha = sm.cross(&al) - beta.cross(&vl);
        let gamma = vl.cross(&sm) + ws.velocity[b].cross(&sm);
        let (ic, bc) = (&ws.composite_inertia[b], &ws.composite_rate[b]);
        let (alpha, beta, gamma) = (alpha.to_vector(), beta.to_vector(), gamma.to_vector());
        ws.p[i] = ic * s;
        ws.q[i] = bc.tr_mul(&s);
        ws.g[i] = sm.cross_force(&ws.force[b]).to_vector() - ic * alpha - bc * beta;
        ws.hv[i] = bc * s + ic * gamma;
        ws.alpha[i] = alpha;
        ws.beta[i] = beta;
        ws.gamma[i] = gamma;
        ws.tau[i] = s.dot(&ws.force[b].to_vector()) + model.armature[i] * a[i];
    }

    // Entries: (i, j) with j an ancestor dof of i (or the same body), and the transposed position.
    let (dq, dv, da) = (&mut ws.dtau_dq, &mut ws.dtau_dv, &mut ws.dtau_da);
    dq.fill(zero);
    dv.fill(zero);
    da.fill(zero);
    for i in 0..6 {
        for j in 0..6 {
            dq[(i, j)] = -(ws.p[i].dot(&ws.alpha[j]) + ws.q[i].dot(&ws.beta[j]));
            dv[(i, j)] = ws.q[i].dot(&ws.motion_subspace[j]) + ws.p[i].dot(&ws.gamma[j]);
            da[(i, j)] = ws.p[i].dot(&ws.motion_subspace[j]);
        }
    }
    for i in 6..nv {
        let mut j = i;
        loop {
            let (pi, qi) = (&ws.p[i], &ws.q[i]);
            dq[(i, j)] = -(pi.dot(&ws.alpha[j]) + qi.dot(&ws.beta[j]));
            dv[(i, j)] = qi.dot(&ws.motion_subspace[j]) + pi.dot(&ws.gamma[j]);
            let mij = pi.dot(&ws.motion_subspace[j]);
            da[(i, j)] = mij;
            if j != i {
                let sj = &ws.motion_subspace[j];
                dq[(j, i)] = sj.dot(&ws.g[i]);
                dv[(j, i)] = sj.dot(&ws.hv[i]);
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

/// World inertia, wrench and rate operator of body `k` (composites start from them).
#[inline(always)]
fn body_terms<T: Scalar>(
    model: &Model<T>,
    kin: &Kinematics<T>,
    ws: &mut DerivativeWorkspace<T>,
    k: usize,
) {
    let y = kin.world[k].act_inertia(&model.body_inertia[k]);
    let (vk, ak) = (ws.velocity[k], ws.acceleration_gf[k]);
    let f: Force<T> = y.mul_motion(&ak) + vk.cross_force(&y.mul_motion(&vk));
    ws.force[k] = f;
    ws.composite_inertia[k] = y.to_matrix();
    ws.composite_rate[k] = rate_operator(&y, &vk);
}
