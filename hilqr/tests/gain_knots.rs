//! A rollout records, per knot, which knot's input and gains its policy applied: the knot itself
//! on the base's mode, the extension's anchor after an early impact (III-D). A planner publishes
//! those gains, since they are what the rollout used.

use hilqr::rollout::{BatchRollout, Candidate, EventDrivenRollout, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::solver::Gains;
use hilqr::systems::{BallMode, BouncingBall};
use hilqr::{ExtensionRule, HybridSystem, IntegratorSettings, Trajectory};
use nalgebra::Vector2;

#[test]
fn an_early_impact_follows_the_backward_extension_and_records_its_gain_knot() {
    let ball = BouncingBall::default();
    let (n, dt) = (80, 0.01);
    let shape = RolloutShape { knots: n, substeps: 1, max_events_per_step: 4, forces_per_knot: 0 };
    let integ = IntegratorSettings::default();
    let engine = EventDrivenRollout;
    let new_slot = || RolloutSlot::new(&shape, PolicyScratch::new(ball.create_data(), 8, n), BatchRollout::<BallMode, 2, 2, 1>::create_workspace(&engine, &shape), BallMode::Falling);
    // The base: dropped from 1 m, zero input; impact at √(2/9.8) ≈ 0.452 s (step 45).
    let mut base = Trajectory::<BallMode, 2, 1>::new(n, 0.0, dt, BallMode::Falling, 4);
    base.recount_transitions();
    let gains = Gains::<2, 1>::new(n);
    let mut slots = vec![new_slot()];
    let candidates = [Candidate::Step(0.0)];
    let batch = PolicyBatch { system: &ball, integrator: &integ, rule: ExtensionRule::None, iterate: (&base, &gains, 1), reference: None, candidates: &candidates, budget: None };
    let spec = RolloutSpec { t0: 0.0, dt, substeps: 1, x0: Vector2::new(1.0, 0.0), mode0: BallMode::Falling };
    engine.rollout_batch(None, &spec, &batch, &mut slots);
    let base = slots[0].buffer.traj.clone();
    assert_eq!(base.all_events().next().unwrap().0, 45);
    // From 0.8 m the ball lands at ≈ 0.404 s (step 40), rising while the base still falls.
    let batch = PolicyBatch { system: &ball, integrator: &integ, rule: ExtensionRule::ByMode, iterate: (&base, &gains, 2), reference: None, candidates: &candidates, budget: None };
    let spec = RolloutSpec { x0: Vector2::new(0.8, 0.0), ..spec };
    let mut slots = vec![new_slot()];
    engine.rollout_batch(None, &spec, &batch, &mut slots);
    let out = &slots[0].buffer;
    assert_eq!(out.traj.all_events().next().unwrap().0, 40);
    assert_eq!(out.gain_knots[10], 10, "on the base's mode the knot's own gains");
    for k in 41..=45 {
        assert_eq!(out.gain_knots[k], 46, "knot {k} follows the backward extension of the rising segment");
    }
    assert_eq!(out.gain_knots[60], 60);
}
