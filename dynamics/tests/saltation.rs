//! Saltation matrices and step linearisations of the A1 as a hybrid system.
//!
//! The main check: a touchdown, composed as Φ_post·Ξ·Φ_pre, equals the finite-difference
//! Jacobian (tangent space) of an event-driven flow — smooth flow of the pre-impact stance set,
//! the plastic impact when the foot height reaches zero (event time re-solved for every
//! perturbation), smooth flow of the post-impact stance set — with the mode sequence held fixed.
//! Dropping the time-jump term of eq. 1 (using D_xR alone) or a wrong ∂_q v⁺ breaks it. Also:
//! the saltation identity Ξ f⁻ = f⁺, step Jacobians against finite differences, and the two
//! event-step linearisations agreeing where they must.

mod common;

use dynamics::hybrid::{
    event_step_derivatives, integrate_jacobians, liftoff_saltation, simultaneous_touchdown_saltation,
    step, step_derivatives, touchdown_saltation, Event, EventPlacement,
};
use dynamics::{difference, foot_heights, impact_map, integrate, stance_dynamics, Data, Model, StanceSet};
use nalgebra::{DMatrix, DVector};

type X = (DVector<f64>, DVector<f64>);

fn plus(model: &Model, x: &X, dx: &DVector<f64>) -> X {
    let nv = model.nv;
    let mut q = x.0.clone();
    integrate(model, &x.0, &dx.rows(0, nv).into_owned(), &mut q).unwrap();
    (q, &x.1 + dx.rows(nv, nv))
}

fn minus(model: &Model, x1: &X, x0: &X) -> DVector<f64> {
    let nv = model.nv;
    let mut dq = DVector::zeros(nv);
    difference(model, &x0.0, &x1.0, &mut dq).unwrap();
    let mut out = DVector::zeros(2 * nv);
    out.rows_mut(0, nv).copy_from(&dq);
    out.rows_mut(nv, nv).copy_from(&(&x1.1 - &x0.1));
    out
}

/// RK4 in local coordinates around each step's start (Runge-Kutta-Munthe-Kaas): the stage
/// derivative of θ (x(t) = x ⊕ θ(t)) is `Jexp6(θ)⁻¹ v` for the base, so the scheme keeps order 4
/// on SE(3) (plain RK4 on tangent vectors drops to order 2 there). `n` equal steps over `t`.
fn flow(model: &Model, data: &mut Data, x: &X, tau: &DVector<f64>, s: StanceSet, t: f64, n: usize) -> X {
    let nv = model.nv;
    let h = t / n as f64;
    let f = |x: &X, th: &DVector<f64>, data: &mut Data| {
        let y = plus(model, x, th);
        let a = stance_dynamics(model, data, &y.0, &y.1, tau, s).unwrap().ddq.clone();
        let mut k = DVector::zeros(2 * nv);
        k.rows_mut(0, nv).copy_from(&y.1);
        let xi = dynamics::spatial::Motion::from_vector(&th.fixed_rows::<6>(0).into_owned());
        let jinv = dynamics::lie::jexp6(&xi).try_inverse().unwrap();
        let vb = jinv * y.1.fixed_rows::<6>(0);
        k.fixed_rows_mut::<6>(0).copy_from(&vb);
        k.rows_mut(nv, nv).copy_from(&a);
        k
    };
    let mut x = x.clone();
    for _ in 0..n {
        let z = DVector::zeros(2 * nv);
        let k1 = f(&x, &z, data);
        let k2 = f(&x, &(&k1 * (0.5 * h)), data);
        let k3 = f(&x, &(&k2 * (0.5 * h)), data);
        let k4 = f(&x, &(&k3 * h), data);
        x = plus(model, &x, &((k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)));
    }
    x
}

fn height(model: &Model, data: &mut Data, q: &DVector<f64>, foot: usize) -> f64 {
    let mut h = [0.0; 4];
    foot_heights(model, data, q, &mut h).unwrap();
    h[foot]
}

const N_PRE: usize = 8;
const N_POST: usize = 16;

/// Event time of the touchdown of `foot` (secant iterations on t ↦ height(flow(x0, t))).
fn event_time(model: &Model, data: &mut Data, x0: &X, tau: &DVector<f64>, s: StanceSet, foot: usize, guess: f64) -> f64 {
    let g = |t: f64, data: &mut Data| {
        let q = flow(model, data, x0, tau, s, t, N_PRE).0;
        height(model, data, &q, foot)
    };
    let (mut t0, mut t1) = (guess * 0.9, guess * 1.1);
    let (mut g0, mut g1) = (g(t0, data), g(t1, data));
    for _ in 0..30 {
        if (g1 - g0).abs() < 1e-300 || g1.abs() < 1e-15 {
            break;
        }
        let t2 = t1 - g1 * (t1 - t0) / (g1 - g0);
        (t0, g0) = (t1, g1);
        t1 = t2;
        g1 = g(t1, data);
    }
    t1
}

/// The event-driven flow over `total`: pre stance, touchdown of `foot` (impact into
/// pre ∪ {foot}), post stance.
#[allow(clippy::too_many_arguments)]
fn event_driven(model: &Model, data: &mut Data, x0: &X, tau: &DVector<f64>, s: StanceSet, foot: usize, total: f64, guess: f64) -> X {
    let te = event_time(model, data, x0, tau, s, foot, guess);
    let xm = flow(model, data, x0, tau, s, te, N_PRE);
    let post = s.with(foot);
    let vp = impact_map(model, data, &xm.0, &xm.1, post).unwrap().v_plus.clone();
    flow(model, data, &(xm.0, vp), tau, post, total - te, N_POST)
}

fn fd_jacobian(model: &Model, x0: &X, eps: f64, mut f: impl FnMut(&X) -> X) -> DMatrix<f64> {
    let n = 2 * model.nv;
    let mut out = DMatrix::zeros(n, n);
    let base = f(x0);
    for j in 0..n {
        let mut e = DVector::zeros(n);
        e[j] = eps;
        let xp = f(&plus(model, x0, &e));
        e[j] = -eps;
        let xm = f(&plus(model, x0, &e));
        let col = (minus(model, &xp, &base) - minus(model, &xm, &base)) / (2.0 * eps);
        out.set_column(j, &col);
    }
    out
}

/// A state near the stand pose with foot `foot` 3 mm above the ground, approaching at 0.3 m/s.
fn approach_state(model: &Model, data: &mut Data, seed: u64, foot: usize) -> (X, DVector<f64>) {
    let map = dynamics::MotorMap::new(model).unwrap();
    let mut q = dynamics::stand_configuration(model, data, &map, &robot::STAND_POSE).unwrap();
    let mut rng = common::rng(seed);
    let dq = common::random_v(model, &mut rng, 0.05);
    let mut q2 = q.clone();
    integrate(model, &q, &dq, &mut q2).unwrap();
    q = q2;
    let h0 = height(model, data, &q, foot);
    q[2] += 0.003 - h0;
    let mut v = common::random_v(model, &mut rng, 0.3);
    dynamics::foot_jacobians(model, data, &q).unwrap();
    let jz = data.feet.jacobian.row(3 * foot + 2).transpose();
    let vz = jz.dot(&v);
    v -= &jz * ((vz + 0.3) / jz.norm_squared());
    let tau = common::random_tau(model, &mut rng) * 0.25;
    ((q, v), tau)
}

#[test]
fn touchdown_saltation_composed_with_the_flows_matches_the_event_driven_flow() {
    let (model, mut data) = common::a1();
    let mut d2 = Data::new(&model);
    for (seed, pre, foot) in [(81u64, 0b1001u32, 1usize), (82, 0b0000, 2), (83, 0b0111, 3)] {
        let s = StanceSet::from_mask(pre);
        let (x0, tau) = approach_state(&model, &mut data, seed, foot);
        let total = 0.03;
        let te = event_time(&model, &mut data, &x0, &tau, s, foot, 0.01);
        assert!(te > 0.0 && te < total, "event at {te}");
        let xm = flow(&model, &mut data, &x0, &tau, s, te, N_PRE);
        assert!(height(&model, &mut data, &xm.0, foot).abs() < 1e-12);
        let xi = touchdown_saltation(&model, &mut data, &xm.0, &xm.1, &tau, s, foot).unwrap().clone();
        let reset = data.hybrid.reset_dx.clone();
        let vp = data.hybrid.v_plus.clone();
        let eps = 1e-6;
        let phi_pre = fd_jacobian(&model, &x0, eps, |x| flow(&model, &mut d2, x, &tau, s, te, N_PRE));
        let post = s.with(foot);
        let phi_post = fd_jacobian(&model, &(xm.0.clone(), vp), eps, |x| {
            flow(&model, &mut d2, x, &tau, post, total - te, N_POST)
        });
        let want = fd_jacobian(&model, &x0, eps, |x| event_driven(&model, &mut d2, x, &tau, s, foot, total, te));
        let got = &phi_post * &xi * &phi_pre;
        let e = common::rel_mat(&got, &want);
        assert!(e < 1e-6, "seed {seed}: Φ_post Ξ Φ_pre vs event-driven FD: {e}");
        // The reset Jacobian alone (D_xR-iLQR) misses the event-time term by far more.
        let e_reset = common::rel_mat(&(&phi_post * &reset * &phi_pre), &want);
        assert!(e_reset > 100.0 * e, "seed {seed}: D_xR alone {e_reset} vs Ξ {e}");
    }
}

#[test]
fn saltation_maps_the_pre_event_flow_to_the_post_event_flow() {
    let (model, mut data) = common::a1();
    for (seed, pre, foot) in [(84u64, 0b0110u32, 0usize), (85, 0b1110, 0)] {
        let s = StanceSet::from_mask(pre);
        let ((q, v), tau) = approach_state(&model, &mut data, seed, foot);
        let xi = touchdown_saltation(&model, &mut data, &q, &v, &tau, s, foot).unwrap().clone();
        let (fm, fp) = (data.hybrid.f_minus.clone(), data.hybrid.f_plus.clone());
        assert!((&xi * &fm - &fp).amax() < 1e-8 * fp.amax().max(1.0));
    }
    // Liftoff: Ξ f⁻ = f⁺ too, and Ξ → I as the normal force → 0 (continuous accelerations).
    let mut rng = common::rng(86);
    let q = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 0.5);
    let tau = common::random_tau(&model, &mut rng);
    let s = StanceSet::ALL4;
    match liftoff_saltation(&model, &mut data, &q, &v, &tau, s, 2) {
        Ok(xi) => {
            let xi = xi.clone();
            let (fm, fp) = (data.hybrid.f_minus.clone(), data.hybrid.f_plus.clone());
            assert!((&xi * &fm - &fp).amax() < 1e-8 * fp.amax().max(1.0));
        }
        Err(e) => assert_eq!(e, dynamics::DynamicsError::NonTransversalEvent),
    }
    assert!(touchdown_saltation(&model, &mut data, &q, &v, &tau, s, 2).is_err());
}

#[test]
fn simultaneous_touchdown_applies_the_feet_in_increasing_index() {
    let (model, mut data) = common::a1();
    let ((q, v), tau) = approach_state(&model, &mut data, 87, 1);
    let s = StanceSet::from_mask(0b0001);
    let both = simultaneous_touchdown_saltation(&model, &mut data, &q, &v, &tau, s, StanceSet::from_mask(0b0110))
        .unwrap()
        .clone();
    let xi1 = touchdown_saltation(&model, &mut data, &q, &v, &tau, s, 1).unwrap().clone();
    let v1 = data.hybrid.v_plus.clone();
    let xi2 = match touchdown_saltation(&model, &mut data, &q, &v1, &tau, s.with(1), 2) {
        Ok(x) => x.clone(),
        Err(_) => data.hybrid.reset_dx.clone(),
    };
    assert!((&both - &xi2 * &xi1).amax() < 1e-9 * both.amax());
}

#[test]
fn step_jacobians_match_finite_differences() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(88);
    let nv = model.nv;
    // integrate_jacobians first.
    let q = common::random_q(&model, &mut rng);
    let w = common::random_v(&model, &mut rng, 0.7);
    let (mut jq, mut jw) = (DMatrix::zeros(nv, nv), DMatrix::zeros(nv, nv));
    integrate_jacobians(&model, &q, &w, &mut jq, &mut jw).unwrap();
    let eps = 1e-6;
    let mut q1 = q.clone();
    integrate(&model, &q, &w, &mut q1).unwrap();
    for j in 0..nv {
        let mut e = DVector::zeros(nv);
        let (mut qa, mut qb, mut d) = (q.clone(), q.clone(), DVector::zeros(nv));
        e[j] = eps;
        integrate(&model, &q, &e, &mut qa).unwrap();
        integrate(&model, &qa, &w, &mut qb).unwrap();
        difference(&model, &q1, &qb, &mut d).unwrap();
        let mut dm = DVector::zeros(nv);
        e[j] = -eps;
        integrate(&model, &q, &e, &mut qa).unwrap();
        integrate(&model, &qa, &w, &mut qb).unwrap();
        difference(&model, &q1, &qb, &mut dm).unwrap();
        assert!(((&d - &dm) / (2.0 * eps) - jq.column(j)).amax() < 1e-7, "jq col {j}");
        let mut wp = w.clone();
        wp[j] += eps;
        integrate(&model, &q, &wp, &mut qb).unwrap();
        difference(&model, &q1, &qb, &mut d).unwrap();
        wp[j] -= 2.0 * eps;
        integrate(&model, &q, &wp, &mut qb).unwrap();
        difference(&model, &q1, &qb, &mut dm).unwrap();
        assert!(((&d - &dm) / (2.0 * eps) - jw.column(j)).amax() < 1e-7, "jw col {j}");
    }
    // The semi-implicit Euler step of a stance mode.
    let v = common::random_v(&model, &mut rng, 1.0);
    let tau = common::random_tau(&model, &mut rng);
    let s = StanceSet::from_mask(0b1010);
    let h = 0.01;
    step_derivatives(&model, &mut data, &q, &v, &tau, s, h).unwrap();
    let (a, b) = (data.hybrid.step_a.clone(), data.hybrid.step_b.clone());
    let mut d2 = Data::new(&model);
    let fa = fd_jacobian(&model, &(q.clone(), v.clone()), eps, |x| {
        step(&model, &mut d2, &x.0, &x.1, &tau, s, h).unwrap();
        (d2.hybrid.q_next.clone(), d2.hybrid.v_next.clone())
    });
    assert!(common::rel_mat(&a, &fa) < 1e-6, "A: {}", common::rel_mat(&a, &fa));
    let x0 = (q.clone(), v.clone());
    step(&model, &mut d2, &q, &v, &tau, s, h).unwrap();
    let base = (d2.hybrid.q_next.clone(), d2.hybrid.v_next.clone());
    for j in 0..nv {
        let mut tp = tau.clone();
        tp[j] += eps;
        step(&model, &mut d2, &q, &v, &tp, s, h).unwrap();
        let xp = (d2.hybrid.q_next.clone(), d2.hybrid.v_next.clone());
        tp[j] -= 2.0 * eps;
        step(&model, &mut d2, &q, &v, &tp, s, h).unwrap();
        let xm = (d2.hybrid.q_next.clone(), d2.hybrid.v_next.clone());
        let col = (minus(&model, &xp, &base) - minus(&model, &xm, &base)) / (2.0 * eps);
        assert!((col - b.column(j)).amax() < 1e-6 * b.amax().max(1.0), "B col {j}");
    }
    let _ = x0;
}

#[test]
fn the_two_event_step_linearisations_agree_where_they_must() {
    let (model, mut data) = common::a1();
    let ((q, v), tau) = approach_state(&model, &mut data, 89, 3);
    let s = StanceSet::from_mask(0b0011);
    let h = 0.01;
    let ev = Event::Touchdown(3);
    // Event at the very end: the exact composition is the paper's Ξ·A_pre(Δ).
    event_step_derivatives(&model, &mut data, &q, &v, &tau, s, h, ev, 1.0, EventPlacement::Exact).unwrap();
    let (ae, be) = (data.hybrid.step_a.clone(), data.hybrid.step_b.clone());
    event_step_derivatives(&model, &mut data, &q, &v, &tau, s, h, ev, 1.0, EventPlacement::AtEnd).unwrap();
    assert!(common::rel_mat(&ae, &data.hybrid.step_a) < 1e-10);
    assert!(common::rel_mat(&be, &data.hybrid.step_b) < 1e-10);
    // Mid-step: the exact one is A_post(Δ − τ)·Ξ·A_pre(τ) built from the separate calls.
    let frac = 0.4;
    event_step_derivatives(&model, &mut data, &q, &v, &tau, s, h, ev, frac, EventPlacement::Exact).unwrap();
    let (a, qn) = (data.hybrid.step_a.clone(), data.hybrid.q_next.clone());
    step_derivatives(&model, &mut data, &q, &v, &tau, s, frac * h).unwrap();
    let a_pre = data.hybrid.step_a.clone();
    let (qm, vm) = (data.hybrid.q_next.clone(), data.hybrid.v_next.clone());
    let xi = touchdown_saltation(&model, &mut data, &qm, &vm, &tau, s, 3).unwrap().clone();
    let vp = data.hybrid.v_plus.clone();
    step_derivatives(&model, &mut data, &qm, &vp, &tau, s.with(3), (1.0 - frac) * h).unwrap();
    let want = &data.hybrid.step_a * &xi * &a_pre;
    assert!(common::rel_mat(&a, &want) < 1e-10);
    assert!((&qn - &data.hybrid.q_next).amax() < 1e-14);
    event_step_derivatives(&model, &mut data, &q, &v, &tau, s, h, ev, frac, EventPlacement::AtEnd).unwrap();
    assert!(common::rel_mat(&a, &data.hybrid.step_a) > 1e-6, "the approximations differ mid-step");
}
