//! The spring-damper ball (V-B): generic conformance (Ξ₁₂ ≠ I although every reset is the
//! identity) and the paper's claim that Ξ reaches a cost no higher than D_xR.

use hilqr::conformance::*;
use hilqr::saltation::saltation;
use hilqr::systems::spring_ball::spring_damper_problem;
use hilqr::systems::{SpringBall, SpringMode};
use hilqr::*;
use nalgebra::{Vector1, Vector2};

#[test]
fn spring_ball_integrate_difference_round_trip() {
    integrate_difference_round_trip::<_, 2, 2, 1>(&SpringBall::default(), &Vector2::new(-0.1, 0.5), &Vector2::new(0.3, -0.2));
}

#[test]
fn spring_ball_derivatives_match_finite_differences() {
    let sut = SpringBall::default();
    for m in [SpringMode::Aerial, SpringMode::Compression, SpringMode::Release] {
        derivatives_match_finite_differences::<_, 2, 2, 1>(&sut, m, 0.0, &Vector2::new(-0.05, -0.7), &Vector1::new(1.0));
    }
}

#[test]
fn spring_ball_saltation_composition_matches_finite_differences_at_touchdown() {
    let sut = SpringBall::default();
    saltation_matches_finite_differences::<_, 2, 2, 1>(&sut, SpringMode::Aerial, 0.0, &Vector2::new(0.01, -2.0), &Vector1::new(0.0), 0.01, 1e-6);
    let xi = saltation::<_, 2, 2, 1>(&sut, &mut (), SpringMode::Aerial, SpringMode::Compression, 0.0, &Vector2::new(0.0, -2.0), &Vector1::new(0.0)).x;
    assert!((xi - nalgebra::Matrix2::identity()).amax() > 1.0, "Ξ₁₂ should not be the identity: {xi}");
}

#[test]
fn spring_ball_xi_cost_not_above_dxr() {
    let run = |tr| {
        let (mut s, x0, seed) = spring_damper_problem(tr);
        s.solve(&x0, SpringMode::Aerial, &seed).unwrap()
    };
    let xi = run(TransitionLinearization::Saltation);
    let dxr = run(TransitionLinearization::ResetJacobian);
    assert_eq!(xi.status, SolveStatus::Converged);
    assert!(xi.cost <= dxr.cost, "Ξ {} D_xR {}", xi.cost, dxr.cost);
}
