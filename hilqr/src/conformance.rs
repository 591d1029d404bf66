//! A generic conformance suite for [`HybridSystem`] implementations (one generic function per
//! law, called with every system from its own `#[test]`; Crocoddyl's NumDiff oracle idea).
//!
//! Each check compares an analytic quantity with a central finite difference taken in tangent
//! coordinates (perturb with `integrate`, compare with `difference`), and panics with the
//! offending entries when they disagree. Broken Jacobians, a wrong saltation matrix, or a
//! manifold whose `integrate`/`difference` do not invert each other all fail here.

use crate::integrator::{step, Event, IntegratorSettings};
use crate::saltation::TransitionLinearization;
use crate::solver::linearize::linearize_step;
use crate::solver::StepLinearization;
use crate::system::{HybridSystem, Input, InputMatrix, State, Tangent, TangentMatrix};
use nalgebra::SMatrix;

fn assert_close<const R: usize, const C: usize>(what: &str, analytic: &SMatrix<f64, R, C>, numeric: &SMatrix<f64, R, C>, tol: f64) {
    let scale = 1.0f64.max(numeric.amax());
    let err = (analytic - numeric).amax();
    assert!(err <= tol * scale, "{what}: max error {err:e} > {tol:e}·{scale}\nanalytic {analytic}\nnumeric {numeric}");
}

/// `difference(x, integrate(x, v)) = v` and `integrate(x0, difference(x0, x1)) = x1`.
pub fn integrate_difference_round_trip<S, const NX: usize, const NDX: usize, const NU: usize>(sys: &S, x: &State<NX>, v: &Tangent<NDX>)
where
    S: HybridSystem<NX, NDX, NU>,
{
    let x1 = sys.integrate(x, v);
    let back = sys.difference(x, &x1);
    assert_close("difference(x, x ⊕ v) = v", &back, v, 1e-12);
    let again = sys.integrate(x, &back);
    assert_close("x0 ⊕ (x1 ⊖ x0) = x1", &again, &x1, 1e-12);
    assert!(sys.difference(x, x).amax() < 1e-14, "x ⊖ x must be 0");
}

/// Flow, guard and reset Jacobians match central differences at (mode, t, x, u), for every
/// outgoing transition of `mode`.
pub fn derivatives_match_finite_differences<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    mode: S::Mode,
    t: f64,
    x: &State<NX>,
    u: &Input<NU>,
) where
    S: HybridSystem<NX, NDX, NU>,
{
    let mut d = sys.create_data();
    let h = 1e-6;
    let mut fx = TangentMatrix::<NDX>::zeros();
    let mut fu = InputMatrix::<NDX, NU>::zeros();
    sys.flow_jacobians(&mut d, mode, t, x, u, &mut fx, &mut fu);
    let mut nfx = TangentMatrix::<NDX>::zeros();
    let mut nfu = InputMatrix::<NDX, NU>::zeros();
    for i in 0..NDX {
        let mut e = Tangent::<NDX>::zeros();
        e[i] = h;
        let fp = sys.flow(&mut d, mode, t, &sys.integrate(x, &e), u);
        let fm = sys.flow(&mut d, mode, t, &sys.integrate(x, &(-e)), u);
        nfx.set_column(i, &((fp - fm) / (2.0 * h)));
    }
    for i in 0..NU {
        let mut e = Input::<NU>::zeros();
        e[i] = h;
        let fp = sys.flow(&mut d, mode, t, x, &(u + e));
        let fm = sys.flow(&mut d, mode, t, x, &(u - e));
        nfu.set_column(i, &((fp - fm) / (2.0 * h)));
    }
    assert_close("D_x F", &fx, &nfx, 1e-6);
    assert_close("D_u F", &fu, &nfu, 1e-6);
    for &to in sys.transitions(mode) {
        let dg = sys.guard_jacobian(&mut d, mode, to, t, x, u);
        let mut ndx = Tangent::<NDX>::zeros();
        for i in 0..NDX {
            let mut e = Tangent::<NDX>::zeros();
            e[i] = h;
            ndx[i] = (sys.guard(&mut d, mode, to, t, &sys.integrate(x, &e), u) - sys.guard(&mut d, mode, to, t, &sys.integrate(x, &(-e)), u)) / (2.0 * h);
        }
        let mut ndu = Input::<NU>::zeros();
        for i in 0..NU {
            let mut e = Input::<NU>::zeros();
            e[i] = h;
            ndu[i] = (sys.guard(&mut d, mode, to, t, x, &(u + e)) - sys.guard(&mut d, mode, to, t, x, &(u - e))) / (2.0 * h);
        }
        let ndt = (sys.guard(&mut d, mode, to, t + h, x, u) - sys.guard(&mut d, mode, to, t - h, x, u)) / (2.0 * h);
        assert_close("D_x g", &dg.dx, &ndx, 1e-6);
        assert_close("D_u g", &dg.du, &ndu, 1e-6);
        assert!((dg.dt - ndt).abs() <= 1e-6 * 1f64.max(ndt.abs()), "D_t g: {} vs {}", dg.dt, ndt);
        let dr = sys.reset_jacobian(&mut d, mode, to, t, x, u);
        let r0 = sys.reset(&mut d, mode, to, t, x, u);
        let mut ndr = TangentMatrix::<NDX>::zeros();
        for i in 0..NDX {
            let mut e = Tangent::<NDX>::zeros();
            e[i] = h;
            let rp = sys.reset(&mut d, mode, to, t, &sys.integrate(x, &e), u);
            let rm = sys.reset(&mut d, mode, to, t, &sys.integrate(x, &(-e)), u);
            ndr.set_column(i, &((sys.difference(&r0, &rp) - sys.difference(&r0, &rm)) / (2.0 * h)));
        }
        assert_close("D_x R", &dr.dx, &ndr, 1e-6);
    }
}

/// Integrates one step of `dt` from (mode, t0, x0) with `u`; the step must contain at least one
/// event. Then the exact composition Φ_post·Ξ·Φ_pre (generic Ξ of eq. 1, with Ξ_u for the
/// input) must equal the central finite-difference Jacobian of the hybrid step with the mode
/// sequence held fixed, to `tol` (1e-6 in the tests). Returns the events of the step.
#[allow(clippy::too_many_arguments)]
pub fn saltation_matches_finite_differences<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    mode: S::Mode,
    t0: f64,
    x0: &State<NX>,
    u: &Input<NU>,
    dt: f64,
    tol: f64,
) -> Vec<Event<S::Mode, NX>>
where
    S: HybridSystem<NX, NDX, NU>,
{
    let mut d = sys.create_data();
    // Substeps of ≤ 1 ms keep the discrete flow close to the continuous one that Ξ describes.
    let integ = IntegratorSettings { event_time_tol: 1e-15, max_root_iterations: 400, max_step: 1e-3, ..Default::default() };
    let mut events = Vec::with_capacity(integ.max_events_per_step);
    let (x1, m1) = step(sys, &mut d, &integ, mode, t0, x0, u, dt, &mut events).expect("nominal step");
    assert!(!events.is_empty(), "the nominal step must contain an event");
    let seq: Vec<_> = events.iter().map(|e| (e.from, e.to)).collect();
    let mut a = TangentMatrix::<NDX>::zeros();
    let mut b = InputMatrix::<NDX, NU>::zeros();
    linearize_step(sys, &mut d, &integ, TransitionLinearization::Saltation, StepLinearization::Exact, mode, t0, dt, x0, u, &events, &mut a, &mut b, None);
    let h = 1e-5;
    let mut run = |x: &State<NX>, uu: &Input<NU>| {
        let mut ev = Vec::with_capacity(integ.max_events_per_step);
        let (xe, me) = step(sys, &mut d, &integ, mode, t0, x, uu, dt, &mut ev).expect("perturbed step");
        let s: Vec<_> = ev.iter().map(|e| (e.from, e.to)).collect();
        assert!(me == m1 && s == seq, "perturbation changed the mode sequence; choose a state further from a second event");
        sys.difference(&x1, &xe)
    };
    let mut na = TangentMatrix::<NDX>::zeros();
    for i in 0..NDX {
        let mut e = Tangent::<NDX>::zeros();
        e[i] = h;
        let p = run(&sys.integrate(x0, &e), u);
        let m = run(&sys.integrate(x0, &(-e)), u);
        na.set_column(i, &((p - m) / (2.0 * h)));
    }
    let mut nb = InputMatrix::<NDX, NU>::zeros();
    for i in 0..NU {
        let mut e = Input::<NU>::zeros();
        e[i] = h;
        let p = run(x0, &(u + e));
        let m = run(x0, &(u - e));
        nb.set_column(i, &((p - m) / (2.0 * h)));
    }
    assert_close("Φ_post·Ξ·Φ_pre vs FD (state)", &a, &na, tol);
    assert_close("Φ_post·Ξ·Φ_pre vs FD (input)", &b, &nb, tol);
    events
}
