//! The A1's objective: hilqr's tracking cost (eq. 34-35, base orientation error as the SE(3)
//! group difference) with two A1 terms.
//!
//! - **GRF-weighted input penalty** (eq. 38-39), the paper's answer to mode mismatch in a
//!   time-stepping simulator: per leg j, w_j = λ_j / Σ_z λ_z from the **iterate's own** normal
//!   forces (the rollout engine's per-knot mean forces), R_j = R_max − w_j (R_max − R_min) on
//!   the leg's three joints; a knot with no foot on the ground (Σλ = 0) gets R_max everywhere.
//!   Updated in [`Cost::observe_iterate`], so the iterate and every candidate of a line search
//!   are scored with the same weights.
//! - **Soft torque barrier**: w·Σ_j max(0, |u_j| − f·τ_max)², since the rollouts clamp the net
//!   torque at τ_max (the tracker's and the boards' limit) and the backward pass, which has no
//!   input constraints, should not plan on torque it will not get.
//! - **Stance forces** (planner.md R2: the stance model holds feet bilaterally and without a
//!   friction limit, the plant does neither): per stance foot of the knot's mode,
//!   w_n·max(0, f_min − f_z)² + w_f·Σ_{t=x,y} max(0, |f_t| − μ f_z)². The value uses the
//!   rollout's **simulated** mean forces ([`Cost::running_with_forces`]); the expansion is
//!   Gauss-Newton with the force Jacobians of the model's projected step
//!   ([`crate::step::knot_forces`]) at the iterate, computed only where a term is active. With
//!   two or more stance feet, also w_i·‖(I − G⁺G) f‖², the internal forces: G is the grasp map
//!   of the stance feet about the base (its null space, the forces that make no wrench, does
//!   not depend on the reference point); the stance model's force null space is otherwise only
//!   regularised by R (planner.md R2).

use crate::grasp::{Forces, InternalForces};
use crate::step::knot_forces;
use crate::system::{A1Data, A1};
use dynamics::chart::State;
use dynamics::StanceSet;
use hilqr::cost::{Cost, RunningExpansion, StateExpansion};
use hilqr::mpc::{HybridReference, TrackingCost, TrackingWeights};
use hilqr::rollout::RolloutBuffer;
use nalgebra::SMatrix;
use robot::{NDX, NUM_LEGS, NUM_MOTORS, NX};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};

type Torques = nalgebra::SVector<f64, NUM_MOTORS>;

/// Longest time (s) past (before) a target transition for which the hybrid cost update (IV-A)
/// compares with that transition's extension: a timing error of a touchdown is a few knots;
/// beyond that the target knot itself is the better comparison.
pub const MAX_EXTENSION_S: f64 = 0.1;

/// Scratch data the cost keeps for concurrent use (≥ the planner's threads; more only waits).
const FORCE_SCRATCH: usize = 4;

/// Weights of the A1 objective, in the tangent layout [base position (base frame), base
/// rotation, joints, base linear velocity (base frame), base angular velocity, joint rates].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct A1Weights {
    /// Base position x, y (1/m²). Default 100.
    pub position_xy: f64,
    /// Base height (1/m²). Default 200.
    pub height: f64,
    /// Base orientation (1/rad²). Default 100.
    pub orientation: f64,
    /// Joint angles (1/rad²). Default 5.
    pub joints: f64,
    /// Base linear velocity (s²/m²). Default 5.
    pub linear_velocity: f64,
    /// Base angular velocity (s²/rad²). Default 1.
    pub angular_velocity: f64,
    /// Joint rates (s²/rad²). Default 0.05.
    pub joint_rates: f64,
    /// Terminal weight as a multiple of the running Q. Default 10.
    pub terminal_factor: f64,
    /// R_min of eq. 39 (1/(N·m)²): the input penalty of a leg carrying all the weight. Default 1e-3.
    pub r_min: f64,
    /// R_max of eq. 39: the penalty of a leg carrying none. Default 1e-2.
    pub r_max: f64,
    /// Scale R with the iterate's contact forces (eq. 38-39); otherwise R = R_max everywhere.
    /// Default true.
    pub grf_weighted_r: bool,
    /// Torque barrier weight w (1/(N·m)²). Default 1.
    pub barrier_weight: f64,
    /// Torque barrier onset as a fraction f of the joint limit. Default 0.8.
    pub barrier_onset: f64,
    /// Least normal force a stance foot should keep, N. Default 5.
    pub min_normal_force: f64,
    /// Weight of the normal-force deficit (1/N²). Default 0.05; 0 switches the stance-force
    /// terms off.
    pub normal_force_weight: f64,
    /// Friction coefficient the plan may use (a margin below the plant's μ = 0.8). Default 0.6.
    pub friction_coefficient: f64,
    /// Weight of a tangential force outside the pyramid |f_x|, |f_y| ≤ μ f_z (1/N²). Default 0.05.
    pub friction_weight: f64,
    /// Weight of the internal forces ‖(I − G⁺G) f‖² of the stance feet (1/N²): the part of the
    /// force distribution that squeezes the ground and makes no wrench on the body. Default 1e-3.
    pub internal_force_weight: f64,
}

impl Default for A1Weights {
    fn default() -> Self {
        Self {
            position_xy: 100.0,
            height: 200.0,
            orientation: 100.0,
            joints: 5.0,
            linear_velocity: 5.0,
            angular_velocity: 1.0,
            joint_rates: 0.05,
            terminal_factor: 10.0,
            r_min: 1e-3,
            r_max: 1e-2,
            grf_weighted_r: true,
            barrier_weight: 1.0,
            barrier_onset: 0.8,
            min_normal_force: 5.0,
            normal_force_weight: 0.05,
            friction_coefficient: 0.6,
            friction_weight: 0.05,
            internal_force_weight: 1e-3,
        }
    }
}

impl A1Weights {
    /// The diagonal Q.
    pub fn q(&self) -> SMatrix<f64, NDX, NDX> {
        let mut d = [0.0; NDX];
        d[0] = self.position_xy;
        d[1] = self.position_xy;
        d[2] = self.height;
        d[3..6].fill(self.orientation);
        d[6..18].fill(self.joints);
        d[18..21].fill(self.linear_velocity);
        d[21..24].fill(self.angular_velocity);
        d[24..36].fill(self.joint_rates);
        SMatrix::from_diagonal(&nalgebra::SVector::from(d))
    }

    /// Tracking weights with R = R_max (the GRF scaling, when on, replaces it per knot).
    pub fn tracking(&self) -> TrackingWeights<NDX, NUM_MOTORS> {
        let q = self.q();
        TrackingWeights::constant(q, SMatrix::identity() * self.r_max, q * self.terminal_factor)
    }
}

/// The A1 objective over one horizon (see the module docs).
pub struct A1Cost {
    /// The tracking part (target, Q, the per-knot R set from the forces).
    pub tracking: TrackingCost<A1, NX, NDX, NUM_MOTORS>,
    /// Weights.
    pub weights: A1Weights,
    /// Leg (SDK) of each model joint.
    leg_of_joint: [usize; NUM_MOTORS],
    /// Scratch for the foot kinematics and force Jacobians: one per thread that may score or
    /// expand at once (line-search rollouts score in parallel; `observe_iterate_on` spreads the
    /// force Jacobians over the pool), taken by [`A1Cost::scratch`].
    force_data: Vec<Mutex<A1Data>>,
    /// Knot interval, s.
    dt: f64,
    /// Per horizon knot, the force Jacobians at the iterate's (x_k, u_k) where a force term is
    /// active, computed once per iterate in `observe_iterate` (the backward pass may run
    /// several times per iterate as μ rises).
    force_jacobians: Vec<Option<ForceJacobian>>,
}

/// Cached force Jacobians of one knot and the point they were taken at.
#[derive(Clone, Copy)]
struct ForceJacobian {
    x: State,
    u: Torques,
    jx: SMatrix<f64, 12, NDX>,
    ju: SMatrix<f64, 12, NUM_MOTORS>,
}

/// One knot's running cost by term ([`A1Cost::terms`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CostTerms {
    /// State and input tracking (eq. 34, with the GRF-weighted R of eq. 38-39).
    pub tracking: f64,
    /// The soft torque barrier.
    pub barrier: f64,
    /// Normal-force deficit, friction-cone excess and internal forces of the stance feet.
    pub stance_forces: f64,
}

/// The active stance-force residuals of one foot: (value, ∂r/∂(f_x, f_y, f_z), weight).
fn force_residuals(w: &A1Weights, f: &[f64]) -> [(f64, [f64; 3], f64); 3] {
    let (fx, fy, fz) = (f[0], f[1], f[2]);
    let mu = w.friction_coefficient;
    [
        ((w.min_normal_force - fz).max(0.0), [0.0, 0.0, -1.0], w.normal_force_weight),
        ((fx.abs() - mu * fz).max(0.0), [fx.signum(), 0.0, -mu], w.friction_weight),
        ((fy.abs() - mu * fz).max(0.0), [0.0, fy.signum(), -mu], w.friction_weight),
    ]
}

impl A1Cost {
    /// The objective tracking `reference` over `horizon` knots from target knot 0.
    pub fn new(a1: &A1, reference: Arc<HybridReference<StanceSet, NX, NUM_MOTORS>>, horizon: usize, weights: A1Weights, hybrid_update: bool) -> Self {
        let tracking = TrackingCost {
            system: a1.clone(),
            reference,
            weights: weights.tracking(),
            offset: 0,
            horizon,
            hybrid_update,
            max_extension: MAX_EXTENSION_S,
            input_weights: vec![SMatrix::identity() * weights.r_max; horizon],
        };
        let leg_of_joint = std::array::from_fn(|jm| (0..NUM_MOTORS).find(|&m| a1.chart().v_index(m) == 6 + jm).map_or(0, |m| m / 3));
        let dt = tracking.reference.trajectory().dt;
        Self {
            tracking,
            weights,
            leg_of_joint,
            force_data: (0..FORCE_SCRATCH).map(|_| Mutex::new(hilqr::HybridSystem::create_data(a1))).collect(),
            dt,
            force_jacobians: vec![None; horizon],
        }
    }

    /// The stance-force penalty of a knot at x in `mode` with mean forces `forces` (12, world).
    pub fn force_penalty(&self, mode: StanceSet, x: &State, forces: &[f64]) -> f64 {
        if forces.len() < 3 * NUM_LEGS {
            return 0.0;
        }
        let contact: f64 = (0..NUM_LEGS)
            .filter(|&leg| mode.contains(leg))
            .flat_map(|leg| force_residuals(&self.weights, &forces[3 * leg..3 * leg + 3]))
            .map(|(r, _, w)| w * r * r)
            .sum();
        let internal = match self.internal_forces(mode, x) {
            Some(p) => self.weights.internal_force_weight * p.norm_squared(&Forces::from_column_slice(&forces[..12])),
            None => 0.0,
        };
        contact + internal
    }

    /// A knot's running cost split by term (the sum is [`Cost::running_with_forces`]): for
    /// reading what a plan pays for, e.g. `planner_process`'s `replay_solves` example.
    pub fn terms(&self, k: usize, x: &State, u: &Torques, mode: StanceSet, transitions: usize, forces: &[f64]) -> CostTerms {
        CostTerms {
            tracking: self.tracking.running_in_mode(k, x, u, mode, transitions),
            barrier: self.barrier(u),
            stance_forces: self.force_penalty(mode, x, forces),
        }
    }

    /// The internal-force projector P = I − G⁺G of the stance feet of `mode` at x
    /// ([`crate::grasp`]), or None when the internal-force term is off or fewer than two feet
    /// stand.
    fn internal_forces(&self, mode: StanceSet, x: &State) -> Option<InternalForces> {
        if self.weights.internal_force_weight == 0.0 || mode.len() < 2 {
            return None;
        }
        let feet = {
            let mut data = self.scratch(0);
            data.load(x, &Torques::zeros());
            let (q, _, _, dd, _) = data.parts_with_scratch();
            let p = dynamics::foot_positions(self.tracking.system.model(), dd, q).ok()?;
            [p[0], p[1], p[2], p[3]]
        };
        InternalForces::new(mode, &feet, &nalgebra::Vector3::new(x[0], x[1], x[2]))
    }

    /// Whether any stance-force term is active for a knot in `mode` with `forces`.
    fn force_terms_active(&self, mode: StanceSet, forces: &[f64]) -> bool {
        let internal = self.weights.internal_force_weight != 0.0 && mode.len() >= 2;
        forces.len() >= 3 * NUM_LEGS
            && (internal
                || (self.weights.normal_force_weight != 0.0 || self.weights.friction_weight != 0.0)
                    && (0..NUM_LEGS).any(|leg| {
                        mode.contains(leg) && force_residuals(&self.weights, &forces[3 * leg..3 * leg + 3]).iter().any(|(r, _, w)| *r > 0.0 && *w > 0.0)
                    }))
    }

    /// A free scratch, trying `first` first; waits for `first` when all are taken. Every use
    /// overwrites what it reads, so which one a caller gets cannot change a result.
    fn scratch(&self, first: usize) -> MutexGuard<'_, A1Data> {
        let n = self.force_data.len();
        (0..n)
            .find_map(|i| match self.force_data[(first + i) % n].try_lock() {
                Ok(g) => Some(g),
                Err(TryLockError::Poisoned(e)) => Some(e.into_inner()),
                Err(TryLockError::WouldBlock) => None,
            })
            .unwrap_or_else(|| self.force_data[first % n].lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// The force Jacobians of knots `from..from + out.len()` of `iterate` where a force term is
    /// active, with scratch `scratch`.
    fn force_jacobians_of(&self, iterate: &RolloutBuffer<StanceSet, NX, NUM_MOTORS>, from: usize, scratch: usize, out: &mut [Option<ForceJacobian>]) {
        let t = &iterate.traj;
        for (j, slot) in out.iter_mut().enumerate() {
            let k = from + j;
            let f = iterate.contact_force(k);
            *slot = if self.force_terms_active(t.modes[k], f) { self.force_jacobian_with(scratch, t.modes[k], &t.xs[k], &t.us[k]) } else { None };
        }
    }

    /// The force Jacobians of the projected step at (x, u) in `mode` (None on a model error).
    fn force_jacobian(&self, mode: StanceSet, x: &State, u: &Torques) -> Option<ForceJacobian> {
        self.force_jacobian_with(0, mode, x, u)
    }

    /// [`A1Cost::force_jacobian`] with scratch `scratch` (or the next free one).
    fn force_jacobian_with(&self, scratch: usize, mode: StanceSet, x: &State, u: &Torques) -> Option<ForceJacobian> {
        let (mut jx, mut ju) = (SMatrix::<f64, 12, NDX>::zeros(), SMatrix::<f64, 12, NUM_MOTORS>::zeros());
        let ok = {
            let mut data = self.scratch(scratch);
            knot_forces(self.tracking.system.model(), self.tracking.system.settings.foot_contact(), &mut data, mode, x, u, self.dt, Some((&mut jx, &mut ju)))
                .is_ok()
        };
        (ok && jx.iter().chain(ju.iter()).all(|v| v.is_finite())).then_some(ForceJacobian { x: *x, u: *u, jx, ju })
    }

    /// Adds the Gauss-Newton expansion of [`A1Cost::force_penalty`] at (x, u) of knot k to `out`.
    #[allow(clippy::too_many_arguments)]
    fn add_force_expansion(&self, k: usize, mode: StanceSet, x: &State, u: &Torques, forces: &[f64], out: &mut RunningExpansion<NDX, NUM_MOTORS>) {
        if !self.force_terms_active(mode, forces) {
            return;
        }
        let cached = self.force_jacobians.get(k).copied().flatten().filter(|c| c.x == *x && c.u == *u);
        let Some(ForceJacobian { jx, ju, .. }) = cached.or_else(|| self.force_jacobian(mode, x, u)) else { return };
        for leg in (0..NUM_LEGS).filter(|&l| mode.contains(l)) {
            for (r, g, w) in force_residuals(&self.weights, &forces[3 * leg..3 * leg + 3]) {
                if r <= 0.0 || w == 0.0 {
                    continue;
                }
                let grad_x = jx.fixed_rows::<3>(3 * leg).transpose() * nalgebra::Vector3::from(g);
                let grad_u = ju.fixed_rows::<3>(3 * leg).transpose() * nalgebra::Vector3::from(g);
                out.lx += grad_x * (2.0 * w * r);
                out.lu += grad_u * (2.0 * w * r);
                out.lxx += grad_x * grad_x.transpose() * (2.0 * w);
                out.luu += grad_u * grad_u.transpose() * (2.0 * w);
                out.lux += grad_u * grad_x.transpose() * (2.0 * w);
            }
        }
        if let Some(p) = self.internal_forces(mode, x).map(|i| i.projector()) {
            // w‖P f‖²: gradient 2w Jᵀ P f, Gauss-Newton Hessian 2w Jᵀ P J (P symmetric, idempotent).
            let w = self.weights.internal_force_weight;
            let pf = p * Forces::from_column_slice(&forces[..12]);
            out.lx += jx.transpose() * pf * (2.0 * w);
            out.lu += ju.transpose() * pf * (2.0 * w);
            let (pjx, pju) = (p * jx, p * ju);
            out.lxx += jx.transpose() * pjx * (2.0 * w);
            out.luu += ju.transpose() * pju * (2.0 * w);
            out.lux += ju.transpose() * pjx * (2.0 * w);
        }
    }

    /// R of one knot from its mean contact forces (12 entries, world, SDK legs), eq. 38-39.
    pub fn grf_input_weight(&self, forces: &[f64]) -> SMatrix<f64, NUM_MOTORS, NUM_MOTORS> {
        let w = &self.weights;
        let lambda: [f64; NUM_LEGS] = std::array::from_fn(|leg| forces.get(3 * leg + 2).copied().unwrap_or(0.0).max(0.0));
        let total: f64 = lambda.iter().sum();
        let mut r = SMatrix::<f64, NUM_MOTORS, NUM_MOTORS>::zeros();
        for jm in 0..NUM_MOTORS {
            let share = if total > 1e-9 { lambda[self.leg_of_joint[jm]] / total } else { 0.0 };
            r[(jm, jm)] = w.r_max - share * (w.r_max - w.r_min);
        }
        r
    }

    fn barrier(&self, u: &Torques) -> f64 {
        let onset = self.weights.barrier_onset * robot::TORQUE_LIMIT;
        u.iter().map(|&t| (t.abs() - onset).max(0.0).powi(2)).sum::<f64>() * self.weights.barrier_weight
    }

    fn add_barrier_expansion(&self, u: &Torques, out: &mut RunningExpansion<NDX, NUM_MOTORS>) {
        let onset = self.weights.barrier_onset * robot::TORQUE_LIMIT;
        let w = self.weights.barrier_weight;
        for j in 0..NUM_MOTORS {
            let excess = u[j].abs() - onset;
            if excess > 0.0 {
                out.lu[j] += 2.0 * w * excess * u[j].signum();
                out.luu[(j, j)] += 2.0 * w;
            }
        }
    }
}

impl Cost<StanceSet, NX, NDX, NUM_MOTORS> for A1Cost {
    fn running(&self, k: usize, x: &State, u: &Torques) -> f64 {
        self.tracking.running(k, x, u) + self.barrier(u)
    }
    fn running_expansion(&self, k: usize, x: &State, u: &Torques, out: &mut RunningExpansion<NDX, NUM_MOTORS>) {
        self.tracking.running_expansion(k, x, u, out);
        self.add_barrier_expansion(u, out);
    }
    fn terminal(&self, x: &State) -> f64 {
        self.tracking.terminal(x)
    }
    fn terminal_expansion(&self, x: &State, out: &mut StateExpansion<NDX>) {
        self.tracking.terminal_expansion(x, out)
    }
    fn running_in_mode(&self, k: usize, x: &State, u: &Torques, mode: StanceSet, transitions: usize) -> f64 {
        self.tracking.running_in_mode(k, x, u, mode, transitions) + self.barrier(u)
    }
    fn running_expansion_in_mode(&self, k: usize, x: &State, u: &Torques, mode: StanceSet, transitions: usize, out: &mut RunningExpansion<NDX, NUM_MOTORS>) {
        self.tracking.running_expansion_in_mode(k, x, u, mode, transitions, out);
        self.add_barrier_expansion(u, out);
    }
    fn terminal_in_mode(&self, x: &State, mode: StanceSet, transitions: usize) -> f64 {
        self.tracking.terminal_in_mode(x, mode, transitions)
    }
    fn terminal_expansion_in_mode(&self, x: &State, mode: StanceSet, transitions: usize, out: &mut StateExpansion<NDX>) {
        self.tracking.terminal_expansion_in_mode(x, mode, transitions, out)
    }
    fn running_with_forces(&self, k: usize, x: &State, u: &Torques, mode: StanceSet, transitions: usize, forces: &[f64]) -> f64 {
        self.running_in_mode(k, x, u, mode, transitions) + self.force_penalty(mode, x, forces)
    }
    fn running_expansion_with_forces(
        &self,
        k: usize,
        x: &State,
        u: &Torques,
        mode: StanceSet,
        transitions: usize,
        forces: &[f64],
        out: &mut RunningExpansion<NDX, NUM_MOTORS>,
    ) {
        self.running_expansion_in_mode(k, x, u, mode, transitions, out);
        self.add_force_expansion(k, mode, x, u, forces, out);
    }
    fn terms_are_nonnegative(&self) -> bool {
        let w = &self.weights;
        self.tracking.terms_are_nonnegative() && [w.barrier_weight, w.normal_force_weight, w.friction_weight, w.internal_force_weight].iter().all(|&v| v >= 0.0)
    }
    fn observe_iterate(&mut self, iterate: &RolloutBuffer<StanceSet, NX, NUM_MOTORS>) {
        self.observe_iterate_on(iterate, None)
    }
    fn observe_iterate_on(&mut self, iterate: &RolloutBuffer<StanceSet, NX, NUM_MOTORS>, pool: Option<&rayon::ThreadPool>) {
        if iterate.forces_per_knot < 3 * NUM_LEGS {
            return;
        }
        // Knots in contiguous chunks, one scratch per chunk: each knot's Jacobians depend on its
        // own (x, u, mode) alone, so the thread count changes no bit.
        let n = iterate.horizon().min(self.force_jacobians.len());
        let mut jacobians = std::mem::take(&mut self.force_jacobians);
        let workers = pool.map_or(1, |p| p.current_num_threads()).clamp(1, self.force_data.len());
        match pool {
            Some(pool) if workers >= 2 && n >= 2 => {
                use rayon::prelude::*;
                let chunk = n.div_ceil(workers);
                let this = &*self;
                pool.install(|| jacobians[..n].par_chunks_mut(chunk).enumerate().for_each(|(c, out)| this.force_jacobians_of(iterate, c * chunk, c, out)));
            }
            _ => self.force_jacobians_of(iterate, 0, 0, &mut jacobians[..n]),
        }
        self.force_jacobians = jacobians;
        if !self.weights.grf_weighted_r {
            return;
        }
        let n = iterate.horizon().min(self.tracking.input_weights.len());
        for k in 0..n {
            let r = self.grf_input_weight(iterate.contact_force(k));
            self.tracking.input_weights[k] = r;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::Stand;

    #[test]
    fn grf_weights_follow_eq_39_per_leg_and_fall_back_to_r_max_in_flight() {
        let a1 = A1::a1().unwrap();
        let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
        let reference = Arc::new(stand.reference(&a1, 10, 0.01).unwrap());
        let cost = A1Cost::new(&a1, reference, 10, A1Weights::default(), true);
        // FR (SDK leg 0) carries everything: its joints get R_min, the others R_max.
        let mut f = [0.0; 12];
        f[2] = 120.0;
        let r = cost.grf_input_weight(&f);
        for m in 0..NUM_MOTORS {
            let jm = a1.chart().v_index(m) - 6;
            let want = if m / 3 == 0 { 1e-3 } else { 1e-2 };
            assert!((r[(jm, jm)] - want).abs() < 1e-15, "motor {m}: {} vs {want}", r[(jm, jm)]);
        }
        let r = cost.grf_input_weight(&[0.0; 12]);
        assert!(r.diagonal().iter().all(|&v| v == 1e-2));
        // Two equal legs: halfway.
        f[5] = 120.0;
        let r = cost.grf_input_weight(&f);
        let jm = a1.chart().v_index(3) - 6;
        assert!((r[(jm, jm)] - (1e-2 - 0.5 * 9e-3)).abs() < 1e-15);
    }

    #[test]
    fn the_torque_barrier_is_zero_inside_its_onset_and_its_gradient_is_exact() {
        let a1 = A1::a1().unwrap();
        let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
        let reference = Arc::new(stand.reference(&a1, 10, 0.01).unwrap());
        let cost = A1Cost::new(&a1, reference, 10, A1Weights::default(), true);
        let inside = Torques::from_element(20.0);
        assert_eq!(cost.barrier(&inside), 0.0);
        let u = Torques::from_fn(|j, _| if j == 4 { 31.0 } else { -29.5 + j as f64 * 0.1 });
        let mut e = RunningExpansion::default();
        cost.add_barrier_expansion(&u, &mut e);
        let h = 1e-6;
        for j in 0..NUM_MOTORS {
            let mut d = Torques::zeros();
            d[j] = h;
            let fd = (cost.barrier(&(u + d)) - cost.barrier(&(u - d))) / (2.0 * h);
            assert!((fd - e.lu[j]).abs() < 1e-6, "joint {j}: {fd} vs {}", e.lu[j]);
        }
    }

    #[test]
    fn the_internal_force_term_sees_a_squeeze_and_not_a_wrench() {
        let a1 = A1::a1().unwrap();
        let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
        let reference = Arc::new(stand.reference(&a1, 10, 0.01).unwrap());
        let cost = A1Cost::new(&a1, reference, 10, A1Weights::default(), true);
        let p = cost.internal_forces(StanceSet::ALL4, &stand.x).unwrap().projector();
        // FR and FL pulled towards each other along the line joining them: no net wrench.
        let mut data = hilqr::HybridSystem::create_data(&a1);
        data.load(&stand.x, &Torques::zeros());
        let feet: Vec<_> = {
            let (q, _, _, dd, _) = data.parts_with_scratch();
            dynamics::foot_positions(a1.model(), dd, q).unwrap().iter().copied().collect()
        };
        let line = (feet[1] - feet[0]).normalize() * 20.0;
        let mut squeeze = nalgebra::SVector::<f64, 12>::zeros();
        squeeze.fixed_rows_mut::<3>(0).copy_from(&line);
        squeeze.fixed_rows_mut::<3>(3).copy_from(&(-line));
        assert!((p * squeeze - squeeze).amax() < 1e-9, "a squeeze is internal");
        let w = cost.weights.internal_force_weight;
        let penalty = cost.force_penalty(StanceSet::ALL4, &stand.x, squeeze.as_slice()) - cost.force_penalty(StanceSet::ALL4, &stand.x, &[0.0; 12]);
        assert!(penalty >= w * squeeze.norm_squared() - 1e-9);
        // Equal vertical support on every foot makes a wrench; only a small part of it is internal.
        let mut support = nalgebra::SVector::<f64, 12>::zeros();
        for leg in 0..4 {
            support[3 * leg + 2] = 30.0;
        }
        assert!((p * support).norm() < 0.1 * support.norm(), "support is mostly wrench: {}", (p * support).norm());
        assert!(cost.internal_forces(StanceSet(0b0001), &stand.x).is_none(), "one foot has no internal forces");
    }

    #[test]
    fn the_force_jacobians_of_an_iterate_are_taken_at_their_own_knots_on_the_pool_as_serially() {
        let a1 = A1::a1().unwrap();
        let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
        let settings = crate::ProblemSettings { max_iterations: 2, ..Default::default() };
        let mut p = crate::TrackingProblem::stand(&a1, &settings, Some(Arc::clone(&pool))).unwrap();
        let mut x0 = p.stand.x;
        x0[robot::NQ + 1] = 0.3;
        p.solve(&x0, StanceSet::ALL4).unwrap();
        let iterate = p.solver.reference_rollout();
        let n = iterate.horizon();
        let reference = Arc::new(p.stand.reference(&a1, n, iterate.traj.dt).unwrap());
        let mut serial = A1Cost::new(&a1, Arc::clone(&reference), n, A1Weights::default(), true);
        let mut parallel = A1Cost::new(&a1, reference, n, A1Weights::default(), true);
        serial.observe_iterate_on(iterate, None);
        parallel.observe_iterate_on(iterate, Some(&pool));
        let taken: Vec<usize> = (0..n).filter(|&k| serial.force_jacobians[k].is_some()).collect();
        assert!(taken.len() > n / 2, "force terms active at {} of {n} knots", taken.len());
        for &k in &taken {
            let j = serial.force_jacobians[k].unwrap();
            assert!(j.x == iterate.traj.xs[k] && j.u == iterate.traj.us[k], "knot {k}'s Jacobians were taken elsewhere");
        }
        let entries = |c: &A1Cost| c.force_jacobians.iter().map(|j| j.map(|j| (j.x, j.u, j.jx, j.ju))).collect::<Vec<_>>();
        assert!(entries(&serial) == entries(&parallel), "the pool changed the force Jacobians");
    }
}
