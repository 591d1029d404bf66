//! The curved-surface ball (V-C): generic conformance of the dual-number Jacobians (including
//! D_u g of the lift-off guard on λ), a pulse-triggered lift-off exactly at a knot, and the
//! paper's claims: Ξ removes the seeded lift-off and costs less than D_xR.

use hilqr::conformance::*;
use hilqr::integrator::{step, IntegratorSettings};
use hilqr::systems::curved_surface::curved_surface_problem;
use hilqr::systems::{CurvedSurface, SurfaceMode};
use hilqr::*;
use nalgebra::{Vector2, Vector4};

#[test]
fn curved_surface_integrate_difference_round_trip() {
    integrate_difference_round_trip::<_, 4, 4, 2>(&CurvedSurface::default(), &Vector4::new(1.0, -1.0, 0.3, 0.2), &Vector4::new(0.1, 0.2, -0.3, 0.4));
}

#[test]
fn curved_surface_derivatives_match_finite_differences() {
    let sut = CurvedSurface::default();
    let x = Vector4::new(0.8, -1.8330, 1.2, 0.5);
    for m in [SurfaceMode::Free, SurfaceMode::Sliding] {
        derivatives_match_finite_differences::<_, 4, 4, 2>(&sut, m, 0.0, &x, &Vector2::new(0.7, -1.3));
    }
}

#[test]
fn curved_surface_saltation_composition_matches_finite_differences_at_impact_and_liftoff() {
    let sut = CurvedSurface::default();
    // Impact: from just inside the circle moving outward-down.
    saltation_matches_finite_differences::<_, 4, 4, 2>(&sut, SurfaceMode::Free, 0.0, &Vector4::new(0.5, -1.93, 0.5, -1.0), &Vector2::new(0.3, 0.1), 0.01, 1e-6);
    // Lift-off inside a step: λ > 0 at the start and decreasing as the ball climbs the arc
    // against an inward pull.
    let th: f64 = -0.3;
    let x = Vector4::new(2.0 * th.cos(), 2.0 * th.sin(), 0.9 * -th.sin(), 0.9 * th.cos());
    let ev = saltation_matches_finite_differences::<_, 4, 4, 2>(&sut, SurfaceMode::Sliding, 0.0, &x, &Vector2::new(-3.2, 0.0), 0.1, 1e-6);
    assert_eq!(ev[0].to, SurfaceMode::Free);
}

#[test]
fn pulse_triggered_liftoff_is_detected_at_the_knot() {
    let sut = CurvedSurface::default();
    let bottom = Vector4::new(0.0, -2.0, 0.0, 0.0);
    let mut events = Vec::with_capacity(16);
    let settings = IntegratorSettings::default();
    // Without the pulse the ball stays on the surface.
    let (_, m) = step::<_, 4, 4, 2>(&sut, &mut (), &settings, SurfaceMode::Sliding, 0.5, &bottom, &Vector2::zeros(), 0.001, &mut events).unwrap();
    assert_eq!(m, SurfaceMode::Sliding);
    assert!(events.is_empty());
    // A 2mg upward pulse makes λ negative at the knot itself.
    let (_, m) = step::<_, 4, 4, 2>(&sut, &mut (), &settings, SurfaceMode::Sliding, 0.5, &bottom, &Vector2::new(0.0, 2.0 * 9.8), 0.001, &mut events).unwrap();
    assert_eq!(m, SurfaceMode::Free);
    assert_eq!(events.len(), 1);
    assert!(events[0].at_start && events[0].t == 0.5 && events[0].tau == 0.0, "{:?}", events[0]);
}

#[test]
fn curved_surface_xi_removes_the_seeded_liftoff_and_beats_dxr() {
    let run = |tr| {
        let (mut s, x0, seed) = curved_surface_problem(tr);
        let rep = s.solve(&x0, SurfaceMode::Free, &seed).unwrap();
        (rep, s.trajectory().mode_sequence())
    };
    let (xi, xi_modes) = run(TransitionLinearization::Saltation);
    let (dxr, _) = run(TransitionLinearization::ResetJacobian);
    assert_eq!(xi.history[0].modes.transitions, 3, "seed: impact, lift-off, impact");
    assert_eq!(xi.status, SolveStatus::Converged);
    assert_eq!(xi_modes, vec![SurfaceMode::Free, SurfaceMode::Sliding]);
    assert!(xi.cost <= dxr.cost, "Ξ {} D_xR {}", xi.cost, dxr.cost);
}
