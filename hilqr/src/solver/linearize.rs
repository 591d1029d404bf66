//! Linearisation of every step of the reference: x_{k+1} ≈ A_k δx_k + B_k δu_k (tangent
//! coordinates), with transitions mapped by Ξ or D_xR (eq. 27-28 or the exact composition).

use super::settings::StepLinearization;
use crate::integrator::{flow_interval, Event, IntegratorSettings};
use crate::saltation::{transition_jacobian, TransitionLinearization};
use crate::system::{HybridSystem, Input, InputMatrix, State, TangentMatrix};

/// The map from (δx_k, δu_k) to the perturbation of the pre-event state of one event, used to
/// expand a transition cost J_Nj back to the knot.
#[derive(Clone, Copy, Debug)]
pub struct PreEventMap<const NDX: usize, const NU: usize> {
    /// ∂δx(t̄⁻)/∂δx_k.
    pub x: TangentMatrix<NDX>,
    /// ∂δx(t̄⁻)/∂δu_k.
    pub u: InputMatrix<NDX, NU>,
}

/// Linearises step k from (x, u) in `mode` with its `events`; writes A, B and (if
/// `pre_maps` is given) one pre-event map per event.
#[allow(clippy::too_many_arguments)]
pub fn linearize_step<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    integ: &IntegratorSettings,
    transition: TransitionLinearization,
    kind: StepLinearization,
    mode: S::Mode,
    t0: f64,
    dt: f64,
    x: &State<NX>,
    u: &Input<NU>,
    events: &[Event<S::Mode, NX>],
    a: &mut TangentMatrix<NDX>,
    b: &mut InputMatrix<NDX, NU>,
    mut pre_maps: Option<&mut Vec<PreEventMap<NDX, NU>>>,
) where
    S: HybridSystem<NX, NDX, NU>,
{
    if let Some(p) = pre_maps.as_deref_mut() {
        p.clear();
    }
    if events.is_empty() || kind == StepLinearization::EventAtEnd {
        // Smooth step of the start mode over the whole Δ (eq. 27 when an event follows).
        flow_interval(sys, data, integ.method, integ.max_step, mode, t0, x, u, dt, Some((&mut *a, &mut *b)));
        for e in events {
            if let Some(p) = pre_maps.as_deref_mut() {
                p.push(PreEventMap { x: *a, u: *b });
            }
            let tj = transition_jacobian(transition, sys, data, e.from, e.to, e.t, &e.x_minus, u);
            // eq. 28: δx⁺ = Ξ δx⁻ (the paper's backward pass has no Ξ_u term).
            *a = tj.x * *a;
            *b = tj.x * *b;
        }
        return;
    }
    // Exact composition Φ_post·Ξ·Φ_pre (with Ξ_u) over the segments of the step.
    let mut phi = TangentMatrix::<NDX>::zeros();
    let mut gam = InputMatrix::<NDX, NU>::zeros();
    a.fill_with_identity();
    b.fill(0.0);
    let mut seg_mode = mode;
    let mut seg_x = *x;
    let mut seg_t = t0;
    for e in events {
        flow_interval(sys, data, integ.method, integ.max_step, seg_mode, seg_t, &seg_x, u, e.t - seg_t, Some((&mut phi, &mut gam)));
        *a = phi * *a;
        *b = phi * *b + gam;
        if let Some(p) = pre_maps.as_deref_mut() {
            p.push(PreEventMap { x: *a, u: *b });
        }
        let tj = transition_jacobian(transition, sys, data, e.from, e.to, e.t, &e.x_minus, u);
        *a = tj.x * *a;
        *b = tj.x * *b + tj.u;
        seg_mode = e.to;
        seg_x = e.x_plus;
        seg_t = e.t;
    }
    flow_interval(sys, data, integ.method, integ.max_step, seg_mode, seg_t, &seg_x, u, t0 + dt - seg_t, Some((&mut phi, &mut gam)));
    *a = phi * *a;
    *b = phi * *b + gam;
}
