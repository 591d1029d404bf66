//! The `*_at_placements` variants reuse the joint placements another algorithm left at the same q
//! and must give the bits of the algorithms that compute them: the simulator and the planner's
//! stance dynamics rely on that to stay bit-identical to the code before the reuse. A second
//! data, whose placements are left at another q, shows that the placements are what is read.

mod common;

use dynamics::{
    crba, foot_jacobians, foot_jacobians_at_placements, nonlinear_effects,
    nonlinear_effects_at_placements,
};

#[test]
fn the_bias_and_the_foot_jacobians_at_crba_placements_are_the_same_bits() {
    let (model, mut fresh) = common::a1();
    let (_, mut reused) = common::a1();
    let mut rng = common::rng(11);
    for _ in 0..50 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let b = nonlinear_effects(&model, &mut fresh, &q, &v)
            .unwrap()
            .clone();
        let j = foot_jacobians(&model, &mut fresh, &q).unwrap().clone();
        crba(&model, &mut reused, &q).unwrap();
        let b2 = nonlinear_effects_at_placements(&model, &mut reused, &v)
            .unwrap()
            .clone();
        let j2 = foot_jacobians_at_placements(&model, &mut reused)
            .unwrap()
            .clone();
        assert!(
            b.iter()
                .zip(b2.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "bias {b} vs {b2}"
        );
        assert!(
            j.iter()
                .zip(j2.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()),
            "jacobian {j} vs {j2}"
        );
        assert_eq!(fresh.feet.position, reused.feet.position);
    }
}

#[test]
fn the_placements_read_are_those_left_in_data() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(12);
    let q1 = common::random_q(&model, &mut rng);
    let q2 = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 2.0);
    let at_q1 = nonlinear_effects(&model, &mut data, &q1, &v)
        .unwrap()
        .clone();
    crba(&model, &mut data, &q2).unwrap();
    let at_q2 = nonlinear_effects_at_placements(&model, &mut data, &v)
        .unwrap()
        .clone();
    assert_eq!(
        at_q2,
        nonlinear_effects(&model, &mut data, &q2, &v)
            .unwrap()
            .clone()
    );
    assert_ne!(at_q1, at_q2);
}
