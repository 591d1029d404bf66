//! The hybrid backward pass (eq. 29-33) with Levenberg-Marquardt regularisation on Q_uu.
//!
//! Three named steps per knot, from k = N − 1 down to 0:
//! 1. action value: Q_x = J_x + Aᵀ V_x', Q_u = J_u + Bᵀ V_x', Q_xx = J_xx + Aᵀ V_xx' A,
//!    Q_ux = J_ux + Bᵀ V_xx' A, Q_uu = J_uu + Bᵀ V_xx' B, where A and B already contain Ξ (or
//!    D_xR) on steps with events, plus the transition-cost terms f_·ᵀ J_Nj (eq. 29-33);
//! 2. gains: u_ff = −(Q_uu + μI)⁻¹ Q_u, K = −(Q_uu + μI)⁻¹ Q_ux (eq. 15);
//! 3. value: V_x = Q_x + Kᵀ Q_uu u_ff + Kᵀ Q_u + Q_uxᵀ u_ff, V_xx = Q_xx + Kᵀ Q_uu K + Kᵀ Q_ux
//!    + Q_uxᵀ K (the form of [20] that stays exact for regularised gains).
//!
//! Expected reduction (eq. 21 with the α²/2 erratum): δJ(α) = α Σ u_ffᵀ Q_u + α²/2 Σ u_ffᵀ Q_uu u_ff.
//! The convergence measure is the same sum for the unregularised Newton step −Q_uu⁻¹ Q_u, so
//! that a large μ (which shrinks u_ff) cannot fake convergence.

use super::linearize::PreEventMap;
use crate::cost::{Cost, RunningExpansion, StateExpansion};
use crate::system::{Input, InputMatrix, Tangent, TangentMatrix};
use crate::trajectory::Trajectory;
use nalgebra::{Cholesky, SMatrix};

/// Per-knot storage of the backward pass, sized once.
#[derive(Clone, Debug)]
pub struct Gains<const NDX: usize, const NU: usize> {
    /// Feedback K_k.
    pub K: Vec<SMatrix<f64, NU, NDX>>,
    /// Feedforward u_ff,k.
    pub k: Vec<Input<NU>>,
}

impl<const NDX: usize, const NU: usize> Gains<NDX, NU> {
    /// Zero gains for `n` knots.
    pub fn new(n: usize) -> Self {
        Self { K: vec![SMatrix::zeros(); n], k: vec![Input::zeros(); n] }
    }
    /// Number of knots.
    pub fn len(&self) -> usize {
        self.k.len()
    }
    /// True when sized for zero knots.
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
    /// Receding-horizon shift by `m` knots, in place; the freed tail holds the last gains.
    pub fn shift(&mut self, m: usize) {
        let n = self.len();
        let m = m.min(n);
        if m == 0 || n == 0 {
            return;
        }
        self.K.rotate_left(m);
        self.k.rotate_left(m);
        let keep = n.saturating_sub(m + 1);
        let (kk, kf) = (self.K[keep], self.k[keep]);
        for j in n - m..n {
            self.K[j] = kk;
            self.k[j] = kf;
        }
    }
}

/// Totals of one backward pass.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExpectedReduction {
    /// Σ u_ffᵀ Q_u (negative for a descent direction).
    pub linear: f64,
    /// ½ Σ u_ffᵀ Q_uu u_ff.
    pub quadratic: f64,
    /// δJ(1) of the unregularised Newton step (≤ 0; −∞ if some Q_uu is not positive definite).
    pub unregularized: f64,
}

impl ExpectedReduction {
    /// δJ(α) = α·linear + α²·quadratic (negative = predicted decrease).
    pub fn at(&self, alpha: f64) -> f64 {
        alpha * self.linear + alpha * alpha * self.quadratic
    }
}

/// The backward pass failed: Q_uu + μI was not positive definite at knot `k`.
#[derive(Clone, Copy, Debug)]
pub struct NotPositiveDefinite {
    /// The knot.
    pub k: usize,
}

/// Runs the backward pass over the linearised reference.
#[allow(clippy::too_many_arguments)]
pub fn backward_pass<M: Copy, C, const NX: usize, const NDX: usize, const NU: usize>(
    cost: &C,
    r: &Trajectory<M, NX, NU>,
    a: &[TangentMatrix<NDX>],
    b: &[InputMatrix<NDX, NU>],
    pre_maps: &[Vec<PreEventMap<NDX, NU>>],
    mu: f64,
    gains: &mut Gains<NDX, NU>,
) -> Result<ExpectedReduction, NotPositiveDefinite>
where
    C: Cost<M, NX, NDX, NU>,
{
    backward_pass_with_forces(cost, r, &[], 0, a, b, pre_maps, mu, gains)
}

/// [`backward_pass`] with the reference's mean contact forces per step (`forces_per_knot`
/// entries each), which the running cost's expansion sees ([`Cost::running_expansion_with_forces`]).
#[allow(clippy::too_many_arguments)]
pub fn backward_pass_with_forces<M: Copy, C, const NX: usize, const NDX: usize, const NU: usize>(
    cost: &C,
    r: &Trajectory<M, NX, NU>,
    forces: &[f64],
    forces_per_knot: usize,
    a: &[TangentMatrix<NDX>],
    b: &[InputMatrix<NDX, NU>],
    pre_maps: &[Vec<PreEventMap<NDX, NU>>],
    mu: f64,
    gains: &mut Gains<NDX, NU>,
) -> Result<ExpectedReduction, NotPositiveDefinite>
where
    C: Cost<M, NX, NDX, NU>,
{
    let n = r.horizon();
    let mut term = StateExpansion { vx: Tangent::<NDX>::zeros(), vxx: TangentMatrix::<NDX>::zeros() };
    cost.terminal_expansion_in_mode(&r.xs[n], r.modes[n], r.transitions_before[n], &mut term);
    let mut vx = term.vx;
    let mut vxx = term.vxx;
    let mut l = RunningExpansion::<NDX, NU>::default();
    let mut tc = StateExpansion { vx: Tangent::<NDX>::zeros(), vxx: TangentMatrix::<NDX>::zeros() };
    let mut red = ExpectedReduction::default();
    let with_transition_cost = cost.has_transition_cost();
    let eye_u = SMatrix::<f64, NU, NU>::identity();
    for k in (0..n).rev() {
        // 1. Action value.
        let fk = forces.get(k * forces_per_knot..(k + 1) * forces_per_knot).unwrap_or(&[]);
        cost.running_expansion_with_forces(k, &r.xs[k], &r.us[k], r.modes[k], r.transitions_before[k], fk, &mut l);
        let (ak, bk) = (&a[k], &b[k]);
        let vxx_a = vxx * ak;
        let mut qx = l.lx + ak.transpose() * vx;
        let mut qu = l.lu + bk.transpose() * vx;
        let mut qxx = l.lxx + ak.transpose() * vxx_a;
        let mut qux = l.lux + bk.transpose() * vxx_a;
        let mut quu = l.luu + bk.transpose() * vxx * bk;
        if with_transition_cost {
            for (e, pm) in r.events[k].iter().zip(pre_maps[k].iter()) {
                cost.transition_expansion(e.from, e.to, e.t, &e.x_minus, &mut tc);
                let h_x = tc.vxx * pm.x;
                qx += pm.x.transpose() * tc.vx;
                qu += pm.u.transpose() * tc.vx;
                qxx += pm.x.transpose() * h_x;
                qux += pm.u.transpose() * h_x;
                quu += pm.u.transpose() * tc.vxx * pm.u;
            }
        }
        // 2. Gains.
        let quu_reg = quu + eye_u * mu;
        let Some(chol) = Cholesky::new(quu_reg) else { return Err(NotPositiveDefinite { k }) };
        let kff = -chol.solve(&qu);
        let kfb = -chol.solve(&qux);
        red.linear += kff.dot(&qu);
        red.quadratic += 0.5 * kff.dot(&(quu * kff));
        match Cholesky::new(quu) {
            Some(c0) => red.unregularized -= 0.5 * qu.dot(&c0.solve(&qu)),
            None => red.unregularized = f64::NEG_INFINITY,
        }
        // 3. Value function.
        let kt = kfb.transpose();
        vx = qx + kt * (quu * kff) + kt * qu + qux.transpose() * kff;
        vxx = qxx + kt * quu * kfb + kt * qux + qux.transpose() * kfb;
        vxx = (vxx + vxx.transpose()) * 0.5;
        gains.K[k] = kfb;
        gains.k[k] = kff;
    }
    Ok(red)
}
