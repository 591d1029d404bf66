//! One-knot prediction where the simulated feet slide (the stand with every hip abduction
//! motor 8 N·m off its holding torque: FR and RR at the friction limit): the projected step
//! with Coulomb feet predicts the simulator's knot, the sticking feet do not. Where nothing
//! slides (4 N·m) every model is the sticking one.
//!
//! Perturbations are the standard ones scaled by 0.02 (joint rates ±4 mrad/s, torques
//! ±0.04 N·m): at full size (±0.2 rad/s) the perturbed plant's first substep stops the joint
//! rates with more friction than the nominal's and slides where the nominal does not, so the
//! error measures that kink, not the linearisation (0.14 already at 2 N·m).
//!
//! Measured medians (2026-12-24): at 8 N·m sticking 0.662, free 0.323, along-friction 0.081,
//! Coulomb 0.038; at 4 N·m 0.0040 for all.

use hilqr::{StepLinearization, TransitionLinearization};
use planner::prediction::{one_knot_error, rollout_once, sliding_case, standard_perturbation, KnotCase};
use planner::{FootSlip, SimRollout, SimRolloutSettings, Stand, A1};

const SCALE: f64 = 0.02;

fn median_error(a1: &A1, case: &KnotCase, slip: FootSlip) -> f64 {
    let mut a1 = a1.clone();
    a1.settings.foot_slip = slip;
    let engine = SimRollout::new(&a1, SimRolloutSettings::default()).unwrap();
    let mut errs: Vec<f64> = (1..=5)
        .map(|s| {
            let (dx, du) = standard_perturbation(s as f64);
            one_knot_error(&a1, &engine, TransitionLinearization::Saltation, StepLinearization::Exact, 0.01, 10, case, &(dx * SCALE), &(du * SCALE))
                .unwrap()
                .relative
        })
        .collect();
    errs.sort_by(|a, b| a.total_cmp(b));
    errs[errs.len() / 2]
}

/// The largest mean |f_t| / f_z of a foot over the simulated knot.
fn friction_use(a1: &A1, case: &KnotCase) -> f64 {
    let engine = SimRollout::new(a1, SimRolloutSettings::default()).unwrap();
    let b = rollout_once(a1, &engine, 0.01, 10, &case.x, case.mode, &case.u).unwrap();
    let f = b.contact_force(0);
    (0..4).map(|i| f[3 * i].hypot(f[3 * i + 1]) / f[3 * i + 2]).fold(0.0, f64::max)
}

#[test]
fn coulomb_feet_predict_a_sliding_knot_and_change_nothing_where_no_foot_slides() {
    let a1 = A1::a1().unwrap();
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    let mu = sim::ContactParams::default().friction;
    let sliding = sliding_case(&a1, &stand, 8.0);
    assert!(friction_use(&a1, &sliding) > mu - 1e-6, "8 N·m must slide a foot on the plant");
    let [stick, free, along, coulomb] =
        [FootSlip::Sticking, FootSlip::Free, FootSlip::AlongFriction, FootSlip::Coulomb].map(|s| median_error(&a1, &sliding, s));
    // Bounds about 2.5× the measured values.
    assert!(stick > 0.4, "sticking feet predicted a sliding knot to {stick}: the case does not test slip");
    assert!(coulomb < 0.1 && along < 0.2, "Coulomb {coulomb}, along-friction {along}");
    assert!(free < 0.6 * stick, "free {free} against sticking {stick}");
    let held = sliding_case(&a1, &stand, 4.0);
    assert!(friction_use(&a1, &held) < 0.6 * mu);
    let e = [FootSlip::Sticking, FootSlip::Free, FootSlip::Coulomb].map(|s| median_error(&a1, &held, s));
    assert!(e[0] < 0.01 && e.iter().all(|&x| x == e[0]), "no slip, yet the models differ: {e:?}");
}
