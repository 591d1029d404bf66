//! The A1 hybrid system against hilqr's conformance suite (flow, guard and reset Jacobians by
//! finite differences; the touchdown saltation matrix against the finite-difference Jacobian of
//! an event-driven step; integrate/difference round trips) at a stand, a two-foot stance and a
//! swing state, and an event-driven drop against the simulator's.

use dynamics::chart::{State, StateTangent};
use dynamics::StanceSet;
use hilqr::conformance::{derivatives_match_finite_differences, integrate_difference_round_trip, saltation_matches_finite_differences};
use hilqr::integrator::{step, IntegratorSettings};
use hilqr::HybridSystem;
use planner::{Stand, Torques, A1};
use robot::{NQ, NV};

/// A deterministic, smallish tangent vector.
fn wiggle(scale: f64, seed: f64) -> StateTangent {
    StateTangent::from_fn(|i, _| ((i as f64 + 1.0) * 1.37 * seed).sin() * scale)
}

fn fixture() -> (A1, Stand) {
    let a1 = A1::a1().unwrap();
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    (a1, stand)
}

/// The stand with joint and base velocities and a torque perturbation.
fn moving(a1: &A1, stand: &Stand, lift: f64) -> (State, Torques) {
    let mut x = a1.integrate(&stand.x, &wiggle(0.02, 1.0));
    x[2] += lift;
    for i in 0..NV {
        x[NQ + i] = 0.3 * ((i as f64) * 0.7).cos();
    }
    let u = stand.u + Torques::from_fn(|j, _| ((j as f64) * 0.9).sin());
    (x, u)
}

#[test]
fn integrate_and_difference_invert_each_other() {
    let (a1, stand) = fixture();
    integrate_difference_round_trip::<_, 37, 36, 12>(&a1, &stand.x, &wiggle(0.3, 2.0));
    let (x, _) = moving(&a1, &stand, 0.05);
    integrate_difference_round_trip::<_, 37, 36, 12>(&a1, &x, &wiggle(0.5, 3.0));
}

#[test]
fn derivatives_match_finite_differences_at_stand() {
    let (a1, stand) = fixture();
    let (x, u) = moving(&a1, &stand, 0.0);
    derivatives_match_finite_differences(&a1, StanceSet::ALL4, 0.0, &x, &u);
}

#[test]
fn derivatives_match_finite_differences_in_two_foot_stance() {
    let (a1, stand) = fixture();
    let (x, u) = moving(&a1, &stand, 0.0);
    // A trot pair: FR (0) and RL (3).
    derivatives_match_finite_differences(&a1, StanceSet(0b1001), 0.0, &x, &u);
}

#[test]
fn derivatives_match_finite_differences_in_swing() {
    let (a1, stand) = fixture();
    let (x, u) = moving(&a1, &stand, 0.04);
    derivatives_match_finite_differences(&a1, StanceSet::NONE, 0.0, &x, &u);
    derivatives_match_finite_differences(&a1, StanceSet(0b0110), 0.0, &x, &u);
}

#[test]
fn touchdown_saltation_matches_the_finite_difference_step_jacobian() {
    let (a1, stand) = fixture();
    // FR and RL stand; FL and RR come down 5 mm above the ground at 0.4 m/s: FL (foot 1)
    // lands first because of the roll.
    let mut x = stand.x;
    let mut roll = StateTangent::zeros();
    roll[3] = 0.02;
    x = a1.integrate(&x, &roll);
    x[2] += 0.004;
    x[NQ + 2] = -0.4;
    x[NQ + 3] = -0.2;
    let events = saltation_matches_finite_differences(&a1, StanceSet::NONE, 0.0, &x, &stand.u, 0.012, 2e-4);
    assert!(events.iter().all(|e| e.to.0 & !e.from.0 != 0), "touchdowns only: {events:?}");
}

#[test]
fn an_event_driven_drop_lands_when_the_simulator_does() {
    let (a1, stand) = fixture();
    let mut x = stand.x;
    x[2] += 0.3;
    let integ = IntegratorSettings { max_step: 1e-3, ..Default::default() };
    let mut data = a1.create_data();
    let mut events = Vec::with_capacity(16);
    let (mut mode, mut t) = (StanceSet::NONE, 0.0);
    let zero = Torques::zeros();
    while events.is_empty() && t < 0.5 {
        match step(&a1, &mut data, &integ, mode, t, &x, &zero, 0.01, &mut events) {
            Ok((x1, m1)) => (x, mode) = (x1, m1),
            // Three plastic impacts stop the fourth foot exactly at the ground: a grazing
            // (ġ = 0) event the integrator refuses, after recording the transversal ones.
            Err(hilqr::IntegrateError::Grazing { .. }) => break,
            Err(e) => panic!("drop: {e}"),
        }
        t += 0.01;
    }
    assert!(!events.is_empty(), "no touchdown in 0.5 s");
    let t_model = events[0].t;
    // The simulator: the same drop, first contact after its step `k` (tests/drop.rs: ≈ 247 ms).
    let mut sim = sim::Simulator::a1(sim::SimParams::default()).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.3).unwrap();
    let mut k = 0;
    while s.contact_mask == 0 {
        sim.step(&mut s, &sim::MotorCommand::ZERO).unwrap();
        k += 1;
    }
    let t_sim = k as f64 * 1e-3;
    assert!((t_model - (2.0 * 0.3 / 9.81f64).sqrt()).abs() < 1e-3, "model touchdown at {t_model} s");
    // The simulator's contact joins 2 mm early (its speculative margin) and is stepped at 1 ms.
    assert!((t_model - t_sim).abs() <= 2.5e-3, "model {t_model} s vs simulator {t_sim} s");
    let landed = events.iter().fold(0, |m, e| m | e.to.0);
    assert!(landed.count_ones() >= 3 && events.iter().all(|e| (e.t - t_model).abs() < 1e-9), "the feet land together: {events:?}");
}

#[test]
fn a_grazing_touchdown_falls_back_to_the_reset_jacobian() {
    let (a1, stand) = fixture();
    let mut data = a1.create_data();
    // FR and RL stand; FL touches down with its foot on the ground.
    let from = StanceSet(0b1001);
    let to = StanceSet(0b1011);
    let at_speed = |vz: f64| {
        let mut x = stand.x;
        x[NQ + 2] = vz; // base moving down at vz, so FL's contact point approaches at ≈ |vz|
        x
    };
    for (vz, grazing) in [(-0.01, true), (-0.3, false)] {
        let x = at_speed(vz);
        let xi = a1.saltation_override(&mut data, from, to, 0.0, &x, &stand.u).unwrap();
        let dr = a1.reset_jacobian(&mut data, from, to, 0.0, &x, &stand.u).dx;
        let diff = (xi - dr).amax();
        if grazing {
            assert_eq!(diff, 0.0, "below 0.05 m/s the map is D_xR");
        } else {
            assert!(diff > 1e-3, "a transversal touchdown uses Ξ, not D_xR ({diff})");
            assert!(xi.iter().all(|v| v.is_finite()));
        }
    }
}
