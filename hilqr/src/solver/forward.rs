//! The forward pass (eq. 18-20 with the erratum of eq. 19):
//! û_k = u_k + α u_ff,k + K_k (x̂_k ⊖ x_k), x̂_{k+1} = f_Δ(x̂_k, û_k) through the event-driven
//! integrator, with (x_k, u_k, K_k, u_ff,k) taken from the reference or its extension (III-D).

use super::backward::Gains;
use super::extension::Extensions;
use super::settings::ExtensionRule;
use crate::cost::Cost;
use crate::integrator::{step, IntegrateError, IntegratorSettings};
use crate::system::{HybridSystem, State};
use crate::trajectory::Trajectory;

/// Rolls out the closed-loop policy of step size `alpha` into `cand`; returns its cost.
#[allow(clippy::too_many_arguments)]
pub fn forward_pass<S, C, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    cost: &C,
    integ: &IntegratorSettings,
    rule: ExtensionRule,
    r: &Trajectory<S::Mode, NX, NU>,
    gains: &Gains<NDX, NU>,
    ext: &mut Extensions<S::Mode, NX>,
    alpha: f64,
    x0: &State<NX>,
    mode0: S::Mode,
    cand: &mut Trajectory<S::Mode, NX, NU>,
) -> Result<f64, IntegrateError>
where
    S: HybridSystem<NX, NDX, NU>,
    C: Cost<S::Mode, NX, NDX, NU>,
{
    let n = r.horizon();
    let mut x = *x0;
    let mut mode = mode0;
    let mut count = 0usize;
    let mut total = 0.0;
    for k in 0..n {
        cand.xs[k] = x;
        cand.modes[k] = mode;
        cand.transitions_before[k] = count;
        let src = ext.source(rule, r, k, mode, count);
        let g = ext.gain_knot(src, k, n);
        let x_ref = ext.state(sys, data, integ, r, src, k);
        let u = r.us[g] + gains.k[g] * alpha + gains.K[g] * sys.difference(&x_ref, &x);
        cand.us[k] = u;
        total += cost.running_in_mode(k, &x, &u, mode, count);
        let tk = r.time(k);
        cand.events[k].clear();
        let (x1, m1) = step(sys, data, integ, mode, tk, &x, &u, r.dt, &mut cand.events[k])?;
        if cost.has_transition_cost() {
            for e in &cand.events[k] {
                total += cost.transition(e.from, e.to, e.t, &e.x_minus);
            }
        }
        count += cand.events[k].len();
        x = x1;
        mode = m1;
    }
    cand.xs[n] = x;
    cand.modes[n] = mode;
    cand.transitions_before[n] = count;
    total += cost.terminal_in_mode(&x, mode, count);
    cand.cost = total;
    Ok(total)
}

/// Rolls out an open-loop or state-feedback seed policy `u_k = policy(k, x_k, mode_k)`.
#[allow(clippy::too_many_arguments)]
pub fn rollout<S, C, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    cost: &C,
    integ: &IntegratorSettings,
    x0: &State<NX>,
    mode0: S::Mode,
    policy: &mut dyn FnMut(usize, &State<NX>, S::Mode) -> crate::system::Input<NU>,
    traj: &mut Trajectory<S::Mode, NX, NU>,
) -> Result<f64, IntegrateError>
where
    S: HybridSystem<NX, NDX, NU>,
    C: Cost<S::Mode, NX, NDX, NU>,
{
    let n = traj.horizon();
    let mut x = *x0;
    let mut mode = mode0;
    let mut count = 0usize;
    let mut total = 0.0;
    for k in 0..n {
        traj.xs[k] = x;
        traj.modes[k] = mode;
        traj.transitions_before[k] = count;
        let u = policy(k, &x, mode);
        traj.us[k] = u;
        total += cost.running_in_mode(k, &x, &u, mode, count);
        let tk = traj.time(k);
        let dt = traj.dt;
        traj.events[k].clear();
        let (x1, m1) = step(sys, data, integ, mode, tk, &x, &u, dt, &mut traj.events[k])?;
        if cost.has_transition_cost() {
            for e in &traj.events[k] {
                total += cost.transition(e.from, e.to, e.t, &e.x_minus);
            }
        }
        count += traj.events[k].len();
        x = x1;
        mode = m1;
    }
    traj.xs[n] = x;
    traj.modes[n] = mode;
    traj.transitions_before[n] = count;
    total += cost.terminal_in_mode(&x, mode, count);
    traj.cost = total;
    Ok(total)
}

/// The cost J of a rolled-out trajectory, summed in the order of the forward pass (running
/// cost of knot k, then the transition costs of step k, then the terminal cost), so that a
/// batch rollout scored afterwards gives the same bits as the incremental sum. Writes
/// `traj.cost` and returns it.
pub fn trajectory_cost<M: Copy, C, const NX: usize, const NDX: usize, const NU: usize>(cost: &C, traj: &mut Trajectory<M, NX, NU>) -> f64
where
    C: Cost<M, NX, NDX, NU>,
{
    let n = traj.horizon();
    let with_transition_cost = cost.has_transition_cost();
    let mut total = 0.0;
    for k in 0..n {
        total += cost.running_in_mode(k, &traj.xs[k], &traj.us[k], traj.modes[k], traj.transitions_before[k]);
        if with_transition_cost {
            for e in &traj.events[k] {
                total += cost.transition(e.from, e.to, e.t, &e.x_minus);
            }
        }
    }
    total += cost.terminal_in_mode(&traj.xs[n], traj.modes[n], traj.transitions_before[n]);
    traj.cost = total;
    total
}

/// The cost J of a rollout as the engine returned it: [`trajectory_cost`] with each knot's
/// running cost given that step's mean contact forces ([`Cost::running_with_forces`]). Writes
/// `buffer.traj.cost` and returns it. The solver scores every candidate with this.
pub fn rollout_cost<M: Copy, C, const NX: usize, const NDX: usize, const NU: usize>(cost: &C, buffer: &mut crate::rollout::RolloutBuffer<M, NX, NU>) -> f64
where
    C: Cost<M, NX, NDX, NU>,
{
    let n = buffer.horizon();
    let with_transition_cost = cost.has_transition_cost();
    let fpk = buffer.forces_per_knot;
    let mut total = 0.0;
    for k in 0..n {
        let forces = &buffer.contact_forces[k * fpk..(k + 1) * fpk];
        let t = &buffer.traj;
        total += cost.running_with_forces(k, &t.xs[k], &t.us[k], t.modes[k], t.transitions_before[k], forces);
        if with_transition_cost {
            for e in &t.events[k] {
                total += cost.transition(e.from, e.to, e.t, &e.x_minus);
            }
        }
    }
    let t = &buffer.traj;
    total += cost.terminal_in_mode(&t.xs[n], t.modes[n], t.transitions_before[n]);
    buffer.traj.cost = total;
    total
}
