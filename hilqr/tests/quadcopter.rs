//! The perching quadcopter (V-D) on a manifold with θ on the circle (NX = 7, NDX = 6):
//! angle wrap-around in integrate/difference, dual-number Jacobians with friction against
//! finite differences, saltation through impact, lift-off and latching, and the claims that
//! Ξ converges where D_xR does not, at no higher cost.

use hilqr::conformance::*;
use hilqr::integrator::{step, IntegratorSettings};
use hilqr::systems::quadcopter::{quad_coordinates, quad_state, quadcopter_problem, quadcopter_seed};
use hilqr::systems::{QuadMode, Quadcopter};
use hilqr::*;
use nalgebra::{SVector, Vector2};

#[test]
fn quadcopter_round_trip_wraps_the_angle() {
    let sut = Quadcopter::default();
    let x = quad_state([1.0, 2.0, 3.0, 0.1, 0.2, 0.3]);
    integrate_difference_round_trip::<_, 7, 6, 2>(&sut, &x, &SVector::<f64, 6>::from([0.1, -0.2, 0.5, 0.3, 0.0, -1.0]));
    // Crossing ±π gives a small difference, not ≈ 2π.
    let a = quad_state([0.0, 0.0, 3.1, 0.0, 0.0, 0.0]);
    let b = quad_state([0.0, 0.0, -3.1, 0.0, 0.0, 0.0]);
    let d = <Quadcopter as HybridSystem<7, 6, 2>>::difference(&sut, &a, &b);
    assert!((d[2] - (2.0 * std::f64::consts::PI - 6.2)).abs() < 1e-12, "{d}");
}

#[test]
fn quadcopter_derivatives_match_finite_differences() {
    let sut = Quadcopter::default();
    // Right edge on the circle, sliding (so friction is active).
    let th: f64 = -1.2;
    let (c, s) = (th.cos(), th.sin());
    let pr = [5.0 * 0.2f64.cos(), 5.0 * 0.2f64.sin()];
    let x = quad_state([pr[0] - 0.125 * c, pr[1] - 0.125 * s, th, 0.3, -1.0, 0.4]);
    for m in [QuadMode::Flight, QuadMode::LeftContact, QuadMode::RightContact, QuadMode::Latched] {
        derivatives_match_finite_differences::<_, 7, 6, 2>(&sut, m, 0.0, &x, &Vector2::new(3.0, 6.0));
    }
}

#[test]
fn quadcopter_saltation_composition_matches_finite_differences() {
    let sut = Quadcopter::default();
    // Flight → right-edge impact inside a 10 ms step.
    let th: f64 = -0.4;
    let x = quad_state([4.5, 1.0, th, 3.0, 0.5, 0.2]);
    let mut ev = Vec::with_capacity(16);
    let mut x_try = x;
    // Move the start so that the impact falls inside the step.
    for _ in 0..200 {
        ev.clear();
        let (_, m) = step::<_, 7, 6, 2>(&sut, &mut (), &IntegratorSettings::default(), QuadMode::Flight, 0.0, &x_try, &Vector2::new(7.0, 7.0), 0.01, &mut ev).unwrap();
        if m != QuadMode::Flight {
            break;
        }
        let (_, _) = (m, ());
        x_try = <Quadcopter as HybridSystem<7, 6, 2>>::integrate(&sut, &x_try, &SVector::<f64, 6>::from([0.01, 0.0, 0.0, 0.0, 0.0, 0.0]));
    }
    let ev = saltation_matches_finite_differences::<_, 7, 6, 2>(&sut, QuadMode::Flight, 0.0, &x_try, &Vector2::new(7.0, 7.0), 0.01, 1e-6);
    assert!(matches!(ev[0].to, QuadMode::LeftContact | QuadMode::RightContact));
}

#[test]
fn quadcopter_xi_converges_and_dxr_does_not() {
    let run = |tr| {
        let (mut s, x0) = quadcopter_problem(tr);
        let sys = s.system;
        s.solve_from_policy(&x0, QuadMode::Flight, &mut |_, _, m| quadcopter_seed(&sys, m)).unwrap()
    };
    let xi = run(TransitionLinearization::Saltation);
    let dxr = run(TransitionLinearization::ResetJacobian);
    assert_eq!(xi.status, SolveStatus::Converged, "{:?}", xi.status);
    assert_ne!(dxr.status, SolveStatus::Converged);
    assert!(xi.cost <= dxr.cost, "Ξ {} D_xR {}", xi.cost, dxr.cost);
    let _ = quad_coordinates;
}
