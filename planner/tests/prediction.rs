//! One-knot prediction of the chosen discrete step (velocity-level projected stance, trapezoidal
//! positions, events composed exactly) against the simulator rollout engine at a stand, a
//! two-foot stance, a touchdown and a liftoff knot; and the measurements that rule out the
//! alternatives (the numbers are in the crate README, from `examples/step_choice.rs`).

use hilqr::{StepLinearization, TransitionLinearization};
use planner::prediction::{one_knot_error, standard_cases, standard_perturbation};
use planner::{SimRollout, SimRolloutSettings, Stand, StepModel, A1};

fn median_error(a1: &A1, case: &planner::prediction::KnotCase, placement: StepLinearization, substeps: usize) -> (f64, usize) {
    let engine = SimRollout::new(a1, SimRolloutSettings::default()).unwrap();
    let mut errs: Vec<f64> = (1..=5)
        .map(|s| {
            let (dx, du) = standard_perturbation(s as f64);
            one_knot_error(a1, &engine, TransitionLinearization::Saltation, placement, 0.01, substeps, case, &dx, &du).unwrap().relative
        })
        .collect();
    errs.sort_by(|a, b| a.total_cmp(b));
    let (dx, du) = standard_perturbation(1.0);
    let events = one_knot_error(a1, &engine, TransitionLinearization::Saltation, placement, 0.01, substeps, case, &dx, &du).unwrap().events;
    (errs[errs.len() / 2], events)
}

#[test]
fn the_chosen_step_predicts_a_simulated_knot_to_two_percent() {
    let a1 = A1::a1().unwrap();
    assert_eq!(a1.settings.step, StepModel::ProjectedTrapezoid);
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    // Measured medians (1 ms substeps): 0.003, 0.004, 0.003, 0.007; bound 0.02 (≈ 3× margin).
    for (name, case) in standard_cases(&a1, &stand) {
        let (e, events) = median_error(&a1, &case, StepLinearization::Exact, 10);
        assert!(e < 0.02, "{name}: median relative error {e}");
        let want_event = matches!(name, "touchdown" | "liftoff");
        assert_eq!(events > 0, want_event, "{name}: {events} events in the nominal knot");
    }
}

#[test]
fn the_alternatives_predict_far_worse_where_the_choice_matters() {
    let mut a1 = A1::a1().unwrap();
    let stand = Stand::new(&a1, &robot::STAND_POSE).unwrap();
    let cases = standard_cases(&a1, &stand);
    // The paper's event-at-end placement at a liftoff knot: measured 0.80.
    let (e, _) = median_error(&a1, &cases[3].1, StepLinearization::EventAtEnd, 10);
    assert!(e > 0.3, "event-at-end liftoff error {e}");
    // Acceleration-level stance dynamics keep a stance foot's velocity error: measured 0.76.
    a1.settings.step = StepModel::AccelerationTrapezoid;
    let (e, _) = median_error(&a1, &cases[0].1, StepLinearization::Exact, 10);
    assert!(e > 0.3, "acceleration-level stand error {e}");
}
