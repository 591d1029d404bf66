//! With the policy re-evaluated at every simulator substep, the α = 0 candidate of the next
//! line search (the iterate followed with the new gains) must reproduce the iterate: the policy
//! compares against the iterate's recorded substep states and starts from its recorded inputs.
//! Interpolating between knots instead misses it (measured: max ‖δx‖ 0.27).

use dynamics::StanceSet;
use hilqr::rollout::{BatchRollout, Candidate, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::HybridSystem;
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::NQ;
use std::sync::Arc;

/// Solves from the stand with a lateral base velocity, then rolls the iterate out at α = 0
/// with fresh gains; returns the iterate's events, the knots the rollout missed by more than
/// `tolerance` (max-norm of the state difference) and the largest miss.
fn zero_step_misses(lateral_velocity: f64, motor_split: bool, tolerance: f64) -> (usize, Vec<usize>, f64) {
    let a1 = A1::a1().unwrap();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let mut settings = ProblemSettings { max_iterations: 2, ..ProblemSettings::default() };
    settings.rollout.motor_split = motor_split;
    let mut p = TrackingProblem::stand(&a1, &settings, Some(Arc::clone(&pool))).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = lateral_velocity;
    p.solve(&x0, StanceSet::ALL4).unwrap();
    p.solver.compute_gains().unwrap(); // new gains, different from those that made the iterate
    let traj = p.solver.trajectory().clone();
    assert_eq!(traj.trace.substeps, 10, "the iterate carries its substep trace");
    let gains = p.solver.gains().clone();
    let st = p.solver.settings;
    let engine = p.solver.rollout_engine();
    let n = traj.horizon();
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: 16, forces_per_knot: engine.forces_per_knot() };
    let mut slots = vec![RolloutSlot::new(&shape, PolicyScratch::new(a1.create_data(), 64, n), engine.create_workspace(&shape), StanceSet::ALL4)];
    let candidates = [Candidate::Step(0.0)];
    let batch = PolicyBatch {
        system: &a1,
        integrator: &st.integrator,
        rule: st.extension,
        iterate: (&traj, &gains, 7),
        reference: None,
        candidates: &candidates,
        budget: None,
    };
    let spec = RolloutSpec { t0: 0.0, dt: traj.dt, substeps: st.substeps, x0, mode0: StanceSet::ALL4 };
    engine.rollout_batch(Some(&pool), &spec, &batch, &mut slots);
    assert!(slots[0].status.is_ok());
    let out = &slots[0].buffer.traj;
    let miss = |k: usize| (out.xs[k] - traj.xs[k]).amax();
    let worst = (0..=n).map(miss).fold(0.0, f64::max);
    ((0..n).map(|k| traj.events[k].len()).sum(), (0..=n).filter(|&k| miss(k) > tolerance).collect(), worst)
}

// Pure torque: nothing but the policy's reference decides the α = 0 rollout, so it is exact.
#[test]
fn the_zero_step_candidate_reproduces_the_iterate_at_every_knot() {
    let (_, missed, _) = zero_step_misses(0.3, false, 0.0);
    assert!(missed.is_empty(), "knots not reproduced: {missed:?}");
}

/// Inside a step with a contact change the rollout is in the iterate's post-event mode, which
/// the by-mode extension rule alone would follow on an extension (another state and input):
/// then the α = 0 rollout left the iterate at the first knot with an event, and no small step
/// could be accepted (a walking solve after a 1.5 m/s push: the α = 0 candidate 10 % above the
/// iterate, `replay_solves --reproduce`).
#[test]
fn the_zero_step_candidate_reproduces_an_iterate_with_contact_changes() {
    let (events, missed, _) = zero_step_misses(0.6, false, 0.0);
    assert!(events > 0, "the iterate changes contact");
    assert!(missed.is_empty(), "knots not reproduced: {missed:?} ({events} events)");
}

/// Through the motor split the boards' PD acts at the end of each substep, with the new gains'
/// diagonal. With the sample's reference as the boards' target it added −kp·h·v⁺ − kd·(v⁺ − v)
/// and the α = 0 rollout left the iterate (a trot solve: its cost 12 % above the iterate's);
/// with the next substep's reference as target and the applied torques in the trace it follows
/// the iterate up to rounding (the implicit PD solves another linear system): measured
/// 5e-11 at 0.3 m/s and 5e-10 at 0.6 m/s (17 events), against a bound of 1e-8; without the
/// lookahead 8e-2. It also needs sliding friction against the slip (`sim`'s PGS): friction
/// skewed by the mass matrix depended on the gains' diagonal.
#[test]
fn the_zero_step_candidate_reproduces_the_iterate_through_the_motor_split() {
    for v in [0.3, 0.6] {
        let (events, missed, worst) = zero_step_misses(v, true, 1e-8);
        assert!(missed.is_empty(), "{v} m/s: knots not reproduced: {missed:?} ({events} events, worst {worst:e})");
    }
}
