//! The default rollout engine: the event-driven integrator ([`crate::integrator::step`]) on
//! the solver's own model, one integrator step per substep with the policy's input held.
//! With one substep per knot it reproduces the solver's classic forward pass bit for bit. A
//! policy's cost budget is charged after every step.

use super::{BatchRollout, LinearPolicy, PolicyQuery, PolicyScratch, RolloutBuffer, RolloutError, RolloutShape, RolloutSpec};
use crate::integrator::step;
use crate::system::HybridSystem;

/// Rolls policies out through the event-driven integrator of the policy's own system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventDrivenRollout;

impl<M, const NX: usize, const NDX: usize, const NU: usize> BatchRollout<M, NX, NDX, NU> for EventDrivenRollout
where
    M: Copy + Eq + Send + Sync,
{
    type Workspace = ();

    fn create_workspace(&self, _shape: &RolloutShape) -> Self::Workspace {}

    fn rollout<S>(
        &self,
        spec: &RolloutSpec<M, NX>,
        policy: &LinearPolicy<'_, S, NX, NDX, NU>,
        scratch: &mut PolicyScratch<M, S::Data, NX>,
        _workspace: &mut (),
        out: &mut RolloutBuffer<M, NX, NU>,
    ) -> Result<(), RolloutError>
    where
        S: HybridSystem<NX, NDX, NU, Mode = M> + Sync,
    {
        policy.begin(scratch);
        let n = out.horizon();
        let m = spec.substeps.max(1);
        let h = spec.dt / m as f64;
        out.traj.t0 = spec.t0;
        out.traj.dt = spec.dt;
        let mut x = spec.x0;
        let mut mode = spec.mode0;
        let mut count = 0usize;
        let mut spent = 0.0;
        for k in 0..n {
            out.begin_knot(k, &x, mode, count);
            let tk = out.traj.time(k);
            for j in 0..m {
                let t = if j == 0 { tk } else { tk + j as f64 * h };
                let q = PolicyQuery { knot: k, substep: j, substeps: m, t, x, mode, transitions: count };
                let p = policy.evaluate(scratch, &q);
                let u = p.u;
                if !u.iter().all(|v| v.is_finite()) {
                    return Err(RolloutError::NonFiniteInput { knot: k });
                }
                if j == 0 {
                    out.traj.us[k] = u;
                    out.gain_knots[k] = p.gain_knot;
                }
                out.record_substep(k, j, &x, mode, &u);
                let before = out.traj.events[k].len();
                let len = if m == 1 { spec.dt } else { h };
                let (x1, m1) = step(policy.system, &mut scratch.data, policy.integrator, mode, t, &x, &u, len, &mut out.traj.events[k])?;
                let after = out.traj.events[k].len();
                for e in &mut out.traj.events[k][before..after] {
                    e.tau = e.t - tk;
                }
                for _ in before..after {
                    out.event_substeps[k].push(j);
                }
                count += after - before;
                x = x1;
                mode = m1;
            }
            if let Some(budget) = &policy.budget {
                budget.charge(&mut spent, out, k, &[])?;
            }
        }
        out.finish(&x, mode, count);
        Ok(())
    }
}
