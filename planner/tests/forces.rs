//! The stance-force model the cost linearises: the projected step's mean contact forces hold
//! the robot's weight at a stand, are zero for swing feet, and their Jacobians match central
//! finite differences; with Coulomb feet, a push that the sticking feet would need more
//! friction for makes them slide on the cone.

use dynamics::chart::StateTangent;
use dynamics::StanceSet;
use hilqr::HybridSystem;
use nalgebra::SMatrix;
use planner::step::{knot_forces, FootContact};
use planner::{Stand, Torques, A1};
use robot::{NDX, NQ, NUM_MOTORS, NV};

#[test]
fn knot_forces_carry_the_weight_and_their_jacobians_match_finite_differences() {
    let a1 = A1::a1().unwrap();
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    let mut data = a1.create_data();
    let h = 0.01;
    let f = knot_forces(a1.model(), FootContact::Sticking, &mut data, StanceSet::ALL4, &stand.x, &stand.u, h, None).unwrap();
    let weight = a1.model().total_mass() * robot::GRAVITY;
    let fz: f64 = (0..4).map(|l| f[3 * l + 2]).sum();
    assert!((fz - weight).abs() < 1e-6 * weight, "Σf_z = {fz} vs m·g = {weight}");
    let two = knot_forces(a1.model(), FootContact::Sticking, &mut data, StanceSet(0b1001), &stand.x, &stand.u, h, None).unwrap();
    assert!(two[3..9].iter().all(|&v| v == 0.0), "swing feet carry nothing: {two:?}");
    // Jacobians at a moving, perturbed two-foot state.
    let mut x = a1.integrate(&stand.x, &StateTangent::from_fn(|i, _| 0.01 * ((i as f64) * 0.77).sin()));
    for i in 0..NV {
        x[NQ + i] = 0.2 * ((i as f64) * 1.3).cos();
    }
    let u = stand.u + Torques::from_fn(|j, _| ((j as f64) * 0.4).sin());
    for mode in [StanceSet::ALL4, StanceSet(0b1001)] {
        let (mut jx, mut ju) = (SMatrix::<f64, 12, NDX>::zeros(), SMatrix::<f64, 12, NUM_MOTORS>::zeros());
        knot_forces(a1.model(), FootContact::Sticking, &mut data, mode, &x, &u, h, Some((&mut jx, &mut ju))).unwrap();
        let e = 1e-6;
        for c in 0..NDX {
            let mut d = StateTangent::zeros();
            d[c] = e;
            let p = knot_forces(a1.model(), FootContact::Sticking, &mut data, mode, &a1.integrate(&x, &d), &u, h, None).unwrap();
            let m = knot_forces(a1.model(), FootContact::Sticking, &mut data, mode, &a1.integrate(&x, &(-d)), &u, h, None).unwrap();
            for r in 0..12 {
                let fd = (p[r] - m[r]) / (2.0 * e);
                assert!((fd - jx[(r, c)]).abs() < 1e-4 * fd.abs().max(1.0), "mode {:04b} ∂f{r}/∂x{c}: analytic {} vs fd {fd}", mode.0, jx[(r, c)]);
            }
        }
        for c in 0..NUM_MOTORS {
            let mut d = Torques::zeros();
            d[c] = e;
            let p = knot_forces(a1.model(), FootContact::Sticking, &mut data, mode, &x, &(u + d), h, None).unwrap();
            let m = knot_forces(a1.model(), FootContact::Sticking, &mut data, mode, &x, &(u - d), h, None).unwrap();
            for r in 0..12 {
                let fd = (p[r] - m[r]) / (2.0 * e);
                assert!((fd - ju[(r, c)]).abs() < 1e-4 * fd.abs().max(1.0), "∂f{r}/∂u{c}: analytic {} vs fd {fd}", ju[(r, c)]);
            }
        }
    }
}

#[test]
fn coulomb_feet_that_need_more_friction_slide_on_the_cone() {
    let a1 = A1::a1().unwrap();
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    let mut data = a1.create_data();
    let mut x = stand.x;
    x[NQ + 1] = 0.6;
    let coulomb = FootContact::Coulomb { friction: 0.3, rows: dynamics::SlideRows::Normal };
    let sticking = knot_forces(a1.model(), FootContact::Sticking, &mut data, StanceSet::ALL4, &x, &stand.u, 0.01, None).unwrap();
    let sliding = knot_forces(a1.model(), coulomb, &mut data, StanceSet::ALL4, &x, &stand.u, 0.01, None).unwrap();
    let ratio = |f: &[f64; 12], l: usize| f[3 * l].hypot(f[3 * l + 1]) / f[3 * l + 2];
    assert!((0..4).any(|l| ratio(&sticking, l) > 0.3), "the test needs a foot outside the cone: {sticking:?}");
    for l in 0..4 {
        assert!(ratio(&sliding, l) <= 0.3 + 1e-9, "leg {l} outside the cone: {}", ratio(&sliding, l));
    }
}
