//! The α = 0 candidate (the iterate followed with the next backward pass's gains) must roll out
//! to the iterate itself, also through the steps in which the iterate bounced: there the
//! rollout is in the iterate's post-impact mode, and following the iterate's recorded
//! substeps — not a reference extension of the next segment — is what reproduces it. Otherwise
//! no small step of the next line search can be accepted (the α → 0 limit is not the iterate).

use hilqr::rollout::{BatchRollout, Candidate, EventDrivenRollout, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::system::{Input, State};
use hilqr::systems::bouncing_ball::{table1_seed_force, table1_settings, Table1Method};
use hilqr::systems::{BallMode, BouncingBall};
use hilqr::*;

#[test]
fn the_zero_step_candidate_reproduces_an_iterate_that_bounces_inside_a_step() {
    let (_, r, mut st) = table1_settings(1, Table1Method::Xi);
    // Coarse knots with substeps, so that impacts fall inside steps.
    st.substeps = 5;
    st.max_iterations = 3;
    let (dt, n) = (0.02, 150);
    let cost = InputEffortCost {
        r: nalgebra::Matrix1::new(r),
        q_terminal: nalgebra::Matrix2::identity() * 100.0,
        x_des: State::<2>::new(1.0, 0.0),
        per_transition: 0.0,
    };
    let mut solver = Solver::new(BouncingBall::default(), cost, st, 0.0, dt, n, BallMode::Falling).unwrap();
    let x0 = State::<2>::new(4.0, 0.0);
    let seed = vec![Input::<1>::new(table1_seed_force(1, 1)); n];
    solver.solve(&x0, BallMode::Falling, &seed).unwrap();
    solver.compute_gains().unwrap();
    let traj = solver.trajectory().clone();
    let events: usize = traj.events.iter().map(|e| e.len()).sum();
    assert!(events > 0, "the iterate bounces");
    let gains = solver.gains().clone();
    let engine = EventDrivenRollout;
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: 8, forces_per_knot: 0 };
    let mut slots = vec![RolloutSlot::new(&shape, PolicyScratch::new(solver.system.create_data(), 64, n), (), BallMode::Falling)];
    let candidates = [Candidate::Step(0.0)];
    let batch = PolicyBatch {
        system: &solver.system,
        integrator: &st.integrator,
        rule: st.extension,
        iterate: (&traj, &gains, 3),
        reference: None,
        candidates: &candidates,
        budget: None,
    };
    let spec = RolloutSpec { t0: 0.0, dt, substeps: st.substeps, x0, mode0: BallMode::Falling };
    engine.rollout_batch(None, &spec, &batch, &mut slots);
    assert!(slots[0].status.is_ok());
    let out = &slots[0].buffer.traj;
    let missed: Vec<usize> = (0..=n).filter(|&k| out.xs[k] != traj.xs[k]).collect();
    assert!(missed.is_empty(), "knots not reproduced: {missed:?} ({events} events)");
}
