//! The bouncing ball (V-A, Table I): generic conformance, the analytic saltation matrix of
//! eq. 43, Zeno detection, and the Table I claims that the paper shows (Ξ ≤ D_xR; 3-3-D_xR does
//! not converge while 3-3-Ξ does).

use hilqr::conformance::*;
use hilqr::integrator::{step, IntegrateError, IntegratorSettings};
use hilqr::saltation::saltation;
use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
use hilqr::systems::{BallMode, BouncingBall};
use hilqr::*;
use nalgebra::{Vector1, Vector2};

#[test]
fn ball_integrate_difference_round_trip() {
    let sut = BouncingBall::default();
    integrate_difference_round_trip::<_, 2, 2, 1>(&sut, &Vector2::new(1.3, -2.0), &Vector2::new(0.2, 0.7));
}

#[test]
fn ball_derivatives_match_finite_differences() {
    let sut = BouncingBall::default();
    for mode in [BallMode::Falling, BallMode::Rising] {
        derivatives_match_finite_differences::<_, 2, 2, 1>(&sut, mode, 0.0, &Vector2::new(0.4, -1.0), &Vector1::new(3.0));
    }
}

#[test]
fn ball_saltation_composition_matches_finite_differences_across_impact() {
    let sut = BouncingBall::default();
    // Falls through z = 0 inside a 10 ms step.
    let ev = saltation_matches_finite_differences::<_, 2, 2, 1>(&sut, BallMode::Falling, 0.0, &Vector2::new(0.01, -2.0), &Vector1::new(4.0), 0.01, 1e-6);
    assert_eq!(ev[0].to, BallMode::Rising);
    // Apex inside a step (identity reset, Ξ = I).
    saltation_matches_finite_differences::<_, 2, 2, 1>(&sut, BallMode::Rising, 0.0, &Vector2::new(1.0, 0.03), &Vector1::new(0.0), 0.01, 1e-6);
}

#[test]
fn ball_analytic_eq43_saltation_equals_generic() {
    let generic = BouncingBall::default();
    let analytic = BouncingBall { analytic_saltation: true, ..generic };
    let x = Vector2::new(0.0, -3.1);
    let u = Vector1::new(2.5);
    let g = saltation::<_, 2, 2, 1>(&generic, &mut (), BallMode::Falling, BallMode::Rising, 0.3, &x, &u).x;
    let a = saltation::<_, 2, 2, 1>(&analytic, &mut (), BallMode::Falling, BallMode::Rising, 0.3, &x, &u).x;
    assert!((g - a).amax() < 1e-12, "generic {g} analytic {a}");
    assert!((g - generic.impact_saltation(&x, &u)).amax() < 1e-12);
    // And it is not the reset Jacobian (the test would be vacuous otherwise).
    assert!((g[(1, 0)]).abs() > 1.0);
}

#[test]
fn zeno_ball_returns_the_zeno_error() {
    // e = 0.5 dropped from 1 cm accumulates infinitely many bounces within 0.14 s.
    let sut = BouncingBall { restitution: 0.5, ..Default::default() };
    let settings = IntegratorSettings { max_events_per_step: 16, ..Default::default() };
    let mut events = Vec::with_capacity(16);
    let r = step::<_, 2, 2, 1>(&sut, &mut (), &settings, BallMode::Falling, 0.0, &Vector2::new(0.01, 0.0), &Vector1::new(0.0), 1.0, &mut events);
    assert!(matches!(r, Err(IntegrateError::Zeno { .. })), "{r:?}");
}

#[test]
fn ball_several_events_in_one_step_are_all_recorded() {
    let sut = BouncingBall::default();
    let mut events = Vec::with_capacity(16);
    let settings = IntegratorSettings::default();
    // Impact then apex inside one 0.5 s step.
    let (x, m) = step::<_, 2, 2, 1>(&sut, &mut (), &settings, BallMode::Falling, 0.0, &Vector2::new(0.05, 0.0), &Vector1::new(0.0), 0.5, &mut events).unwrap();
    assert!(events.len() >= 2, "{events:?}");
    assert_eq!(events[0].to, BallMode::Rising);
    assert_eq!(events[1].to, BallMode::Falling);
    assert!(events[0].x_minus[0].abs() < 1e-9);
    assert!((events[0].x_plus[1] + 0.75 * events[0].x_minus[1]).abs() < 1e-12);
    assert!(x.iter().all(|v| v.is_finite()));
    let _ = m;
}

fn run(optimal: u8, seed: u8, method: Table1Method) -> SolveReport<BallMode> {
    let (mut solver, x0, seed_u) = table1_problem(optimal, seed, method);
    solver.solve(&x0, BallMode::Falling, &seed_u).unwrap()
}

#[test]
fn table1_xi_cost_not_above_dxr_where_the_paper_shows_it() {
    // Rows where the paper reports Ξ < D_xR (1-1, 1-3, 3-1, 3-3) and equal (0-0, 1-0).
    for (opt, seed) in [(1, 1), (3, 3), (0, 0), (1, 0)] {
        let xi = run(opt, seed, Table1Method::Xi);
        let dxr = run(opt, seed, Table1Method::ResetJacobian);
        assert!(xi.cost <= dxr.cost + 1e-9, "row {opt}-{seed}: Ξ {} > D_xR {}", xi.cost, dxr.cost);
    }
}

#[test]
fn table1_3_3_dxr_does_not_converge_while_xi_does() {
    let xi = run(3, 3, Table1Method::Xi);
    let dxr = run(3, 3, Table1Method::ResetJacobian);
    assert_eq!(xi.status, SolveStatus::Converged, "{xi:?}");
    assert_ne!(dxr.status, SolveStatus::Converged);
    assert!(xi.cost < 1.0 && dxr.cost > 5.0, "Ξ {} D_xR {}", xi.cost, dxr.cost);
}
