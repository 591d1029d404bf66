//! Smooth flow of one mode over an interval: classical RK4 in tangent coordinates, or the
//! system's exact flow, with the discrete Jacobians of the step when asked.
//!
//! RK4 on a manifold: kᵢ = F(t + cᵢh, x ⊕ aᵢh·kᵢ₋₁) and x₁ = x ⊕ h/6·(k₁ + 2k₂ + 2k₃ + k₄).
//! Differentiating the stages (the chain rule through `integrate_jacobians`) gives the exact
//! Jacobian of the discrete map, which equals RK4 applied to the variational equations.

use crate::system::{HybridSystem, Input, InputMatrix, State, Tangent, TangentMatrix};

/// How a mode's flow is advanced over a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StepMethod {
    /// Classical fourth-order Runge-Kutta (the default).
    Rk4,
    /// The system's closed-form flow ([`HybridSystem::exact_flow`]).
    Exact,
}

/// Discrete Jacobians of a flow step: A = ∂x₁/∂x₀, B = ∂x₁/∂u (tangent coordinates).
pub type StepJacobians<'a, const NDX: usize, const NU: usize> =
    (&'a mut TangentMatrix<NDX>, &'a mut InputMatrix<NDX, NU>);

/// One RK4 step of size `h` (may be negative: backward flow), Jacobians into `jac` if given.
#[allow(clippy::too_many_arguments)]
pub fn rk4_step<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    mode: S::Mode,
    t: f64,
    x: &State<NX>,
    u: &Input<NU>,
    h: f64,
    jac: Option<StepJacobians<'_, NDX, NU>>,
) -> State<NX>
where
    S: HybridSystem<NX, NDX, NU>,
{
    let k1 = sys.flow(data, mode, t, x, u);
    let v1: Tangent<NDX> = k1 * (0.5 * h);
    let x2 = sys.integrate(x, &v1);
    let k2 = sys.flow(data, mode, t + 0.5 * h, &x2, u);
    let v2: Tangent<NDX> = k2 * (0.5 * h);
    let x3 = sys.integrate(x, &v2);
    let k3 = sys.flow(data, mode, t + 0.5 * h, &x3, u);
    let v3: Tangent<NDX> = k3 * h;
    let x4 = sys.integrate(x, &v3);
    let k4 = sys.flow(data, mode, t + h, &x4, u);
    let v: Tangent<NDX> = (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
    let x1 = sys.integrate(x, &v);
    if let Some((a, b)) = jac {
        let mut fx = TangentMatrix::<NDX>::zeros();
        let mut fu = InputMatrix::<NDX, NU>::zeros();
        let mut jx = TangentMatrix::<NDX>::zeros();
        let mut jv = TangentMatrix::<NDX>::zeros();
        // Stage 1 at x.
        sys.flow_jacobians(data, mode, t, x, u, &mut fx, &mut fu);
        let dk1x = fx;
        let dk1u = fu;
        // Stage 2 at x2 = x ⊕ h/2 k1.
        sys.integrate_jacobians(x, &v1, &mut jx, &mut jv);
        let dx2x = jx + jv * dk1x * (0.5 * h);
        let dx2u = jv * dk1u * (0.5 * h);
        sys.flow_jacobians(data, mode, t + 0.5 * h, &x2, u, &mut fx, &mut fu);
        let dk2x = fx * dx2x;
        let dk2u = fx * dx2u + fu;
        // Stage 3.
        sys.integrate_jacobians(x, &v2, &mut jx, &mut jv);
        let dx3x = jx + jv * dk2x * (0.5 * h);
        let dx3u = jv * dk2u * (0.5 * h);
        sys.flow_jacobians(data, mode, t + 0.5 * h, &x3, u, &mut fx, &mut fu);
        let dk3x = fx * dx3x;
        let dk3u = fx * dx3u + fu;
        // Stage 4.
        sys.integrate_jacobians(x, &v3, &mut jx, &mut jv);
        let dx4x = jx + jv * dk3x * h;
        let dx4u = jv * dk3u * h;
        sys.flow_jacobians(data, mode, t + h, &x4, u, &mut fx, &mut fu);
        let dk4x = fx * dx4x;
        let dk4u = fx * dx4u + fu;
        // Combination.
        sys.integrate_jacobians(x, &v, &mut jx, &mut jv);
        *a = jx + jv * (dk1x + (dk2x + dk3x) * 2.0 + dk4x) * (h / 6.0);
        *b = jv * (dk1u + (dk2u + dk3u) * 2.0 + dk4u) * (h / 6.0);
    }
    x1
}

/// Flows mode `mode` from (t, x) over `h` with `u` held, in ⌈|h| / max_step⌉ equal substeps,
/// accumulating the Jacobians of the whole interval into `jac` if given.
#[allow(clippy::too_many_arguments)]
pub fn flow_interval<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    method: StepMethod,
    max_step: f64,
    mode: S::Mode,
    t: f64,
    x: &State<NX>,
    u: &Input<NU>,
    h: f64,
    jac: Option<StepJacobians<'_, NDX, NU>>,
) -> State<NX>
where
    S: HybridSystem<NX, NDX, NU>,
{
    if h == 0.0 {
        if let Some((a, b)) = jac {
            a.fill_with_identity();
            b.fill(0.0);
        }
        return *x;
    }
    let n = if max_step.is_finite() && max_step > 0.0 { (h.abs() / max_step).ceil().max(1.0) as usize } else { 1 };
    let hs = h / n as f64;
    let mut xk = *x;
    let mut tk = t;
    match jac {
        None => {
            for _ in 0..n {
                xk = one_step(sys, data, method, mode, tk, &xk, u, hs, None);
                tk += hs;
            }
        }
        Some((a, b)) => {
            let mut ai = TangentMatrix::<NDX>::zeros();
            let mut bi = InputMatrix::<NDX, NU>::zeros();
            a.fill_with_identity();
            b.fill(0.0);
            for _ in 0..n {
                xk = one_step(sys, data, method, mode, tk, &xk, u, hs, Some((&mut ai, &mut bi)));
                *b = ai * *b + bi;
                *a = ai * *a;
                tk += hs;
            }
        }
    }
    xk
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn one_step<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    method: StepMethod,
    mode: S::Mode,
    t: f64,
    x: &State<NX>,
    u: &Input<NU>,
    h: f64,
    jac: Option<StepJacobians<'_, NDX, NU>>,
) -> State<NX>
where
    S: HybridSystem<NX, NDX, NU>,
{
    match method {
        StepMethod::Rk4 => rk4_step(sys, data, mode, t, x, u, h, jac),
        StepMethod::Exact => match jac {
            Some((a, b)) => sys
                .exact_flow(data, mode, t, x, u, h, Some((&mut *a, &mut *b)))
                .unwrap_or_else(|| rk4_step(sys, data, mode, t, x, u, h, Some((a, b)))),
            None => sys
                .exact_flow(data, mode, t, x, u, h, None)
                .unwrap_or_else(|| rk4_step(sys, data, mode, t, x, u, h, None)),
        },
    }
}
