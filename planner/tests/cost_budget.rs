//! The simulator engine's cost budget (`hilqr::rollout::budget`): each step is charged with the
//! cost the line search scores it with (its knot's running cost with the step's simulated mean
//! forces), so a rollout is abandoned at the first step where the charged sum passes the limit,
//! and not before. The solver-level property (abandoning changes no bit of a solve) is in
//! `tests/solve.rs`.

use dynamics::StanceSet;
use hilqr::rollout::{BatchBudget, BatchRollout, Candidate, CostOf, PolicyBatch, PolicyScratch, RolloutError, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::{Cost, HybridSystem};
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::{NDX, NQ};
use std::sync::Arc;

#[test]
fn a_rollout_is_abandoned_exactly_at_the_step_whose_cost_passes_the_limit() {
    let a1 = A1::a1().unwrap();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let settings = ProblemSettings { max_iterations: 2, ..ProblemSettings::default() };
    let mut p = TrackingProblem::stand(&a1, &settings, Some(Arc::clone(&pool))).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = 1.0;
    p.solve(&x0, StanceSet::ALL4).unwrap();
    p.solver.compute_gains().unwrap();
    assert!(p.solver.cost.terms_are_nonnegative());
    let traj = p.solver.trajectory().clone();
    let gains = p.solver.gains().clone();
    let st = p.solver.settings;
    let engine = p.solver.rollout_engine();
    let n = traj.horizon();
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: 16, forces_per_knot: engine.forces_per_knot() };
    let mut slots = vec![RolloutSlot::new(&shape, PolicyScratch::new(a1.create_data(), 64, n), engine.create_workspace(&shape), StanceSet::ALL4)];
    let candidates = [Candidate::Step(1.0)];
    let spec = RolloutSpec { t0: 0.0, dt: traj.dt, substeps: st.substeps, x0, mode0: StanceSet::ALL4 };
    let scorer = CostOf::<_, NDX>(&p.solver.cost);
    let mut roll = |limit: Option<f64>| {
        let limits = [limit.unwrap_or(f64::INFINITY)];
        let budget = limit.map(|_| BatchBudget { cost: &scorer, limits: &limits });
        let batch = PolicyBatch {
            system: &a1,
            integrator: &st.integrator,
            rule: st.extension,
            iterate: (&traj, &gains, 3),
            reference: None,
            candidates: &candidates,
            budget,
        };
        engine.rollout_batch(Some(&pool), &spec, &batch, &mut slots);
        (slots[0].status.clone(), slots[0].buffer.clone())
    };
    let (status, full) = roll(None);
    assert!(status.is_ok());
    // The step costs as the line search scores them (`forward::rollout_cost`).
    let cost = &p.solver.cost;
    let t = &full.traj;
    let steps: Vec<f64> = (0..n).map(|k| cost.running_with_forces(k, &t.xs[k], &t.us[k], t.modes[k], t.transitions_before[k], full.contact_force(k))).collect();
    assert!(t.events.iter().any(|e| !e.is_empty()), "the rollout has contact events");
    let mut prefix = 0.0;
    let mut checked = 0;
    for (j, c) in steps.iter().enumerate().take(n - 1) {
        prefix += c;
        if j % 7 != 3 {
            continue;
        }
        // Just below the sum of steps 0..=j: abandoned at step j, not earlier.
        let (below, _) = roll(Some(prefix * (1.0 - 1e-12)));
        assert_eq!(below, Err(RolloutError::OverBudget { knot: j }), "limit just below the cost of steps 0..={j}");
        // Just above it: not at step j (later, or never).
        let (above, _) = roll(Some(prefix * (1.0 + 1e-12)));
        assert!(!matches!(above, Err(RolloutError::OverBudget { knot }) if knot <= j), "limit just above steps 0..={j}: {above:?}");
        checked += 1;
    }
    assert!(checked >= 6);
    // A limit above the whole cost never abandons, and the rollout is the unbudgeted one.
    let (status, again) = roll(Some(steps.iter().sum::<f64>() * 2.0 + 1.0));
    assert!(status.is_ok());
    assert_eq!((&again.traj.xs, &again.traj.us), (&full.traj.xs, &full.traj.us));
}
