//! Offline HiLQR on the A1 through the simulator rollout engine: the solve lowers the cost,
//! both transition maps lower the cost after a 0.6 m/s lateral start, and the
//! result is bit-identical on 1 and 2 rollout threads.

use dynamics::StanceSet;
use hilqr::TransitionLinearization;
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::NQ;
use std::sync::Arc;

fn pool(threads: usize) -> Option<Arc<rayon::ThreadPool>> {
    Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()))
}

fn solve(a1: &A1, vy: f64, transition: TransitionLinearization, iterations: usize, threads: usize) -> (hilqr::SolveReport<StanceSet>, TrackingProblem) {
    solve_with(a1, vy, ProblemSettings { transition, max_iterations: iterations, ..ProblemSettings::default() }, threads)
}

fn solve_with(a1: &A1, vy: f64, settings: ProblemSettings, threads: usize) -> (hilqr::SolveReport<StanceSet>, TrackingProblem) {
    let mut p = TrackingProblem::stand(a1, &settings, pool(threads)).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = vy;
    let r = p.solve(&x0, StanceSet::ALL4).unwrap();
    (r, p)
}

#[test]
fn a_lateral_start_at_0p3_m_s_is_brought_back_toward_the_stand_on_four_loaded_feet() {
    let a1 = A1::a1().unwrap();
    let (r, p) = solve(&a1, 0.3, TransitionLinearization::Saltation, 8, 2);
    let seed = r.history[0].cost;
    // Measured (release, 2026-12-16): 115.5 → 10.66 in 8 iterations.
    assert!(r.cost < 0.15 * seed, "cost {} from seed {seed}", r.cost);
    assert!(r.history.iter().filter(|h| h.alpha == 1.0 && h.candidate.is_some()).count() >= 2, "full steps are accepted: {:?}", r.history);
    // The stance-force terms keep every foot loaded; without them the plan unloads FR to 2 N
    // and it chatters off and on (2 events).
    assert_eq!(p.solver.trajectory().transition_count(), 0);
    let mut off = ProblemSettings { max_iterations: 8, ..ProblemSettings::default() };
    off.weights.normal_force_weight = 0.0;
    off.weights.friction_weight = 0.0;
    let (_, p_off) = solve_with(&a1, 0.3, off, 2);
    assert!(p_off.solver.trajectory().transition_count() > 0, "without the force terms a foot unloads");
}

#[test]
fn every_transition_map_lowers_the_cost_after_a_0p6_m_s_start() {
    // Which of Ξ and D_xR ends lower after a large start is not robust on the A1 (the ordering
    // flipped with the force terms and the rollout details; README), so only what holds in
    // every measured set-up is checked: both lower the cost, through contact changes.
    //
    // This was a 1 m/s start until the simulator got body collision shapes (issue 17): there
    // every rollout falls onto its knees, a contact the planner's model (stance dynamics of the
    // feet) does not have, and no iteration improves on the seed (1 494 → 1 494; at 0.8 m/s
    // 1 299 → 1 131). Measured 2026-12-21 (dev profile, hot crates at opt-level 3).
    let a1 = A1::a1().unwrap();
    for transition in [TransitionLinearization::Saltation, TransitionLinearization::ResetJacobian] {
        let (r, _) = solve(&a1, 0.6, transition, 6, 2);
        let events: usize = r.history.iter().map(|h| h.modes.transitions).max().unwrap_or(0);
        // Measured: seed 661; Ξ 66.3 (23 events in the iterates), D_xR 55.7 (19).
        assert!(r.cost < 0.5 * r.history[0].cost, "{transition:?}: {} from {}", r.cost, r.history[0].cost);
        assert!(events > 0, "{transition:?}: the iterates change contacts (the transition maps are used)");
    }
}

#[test]
fn the_solve_is_bit_identical_on_one_and_two_threads() {
    let a1 = A1::a1().unwrap();
    let (r1, p1) = solve(&a1, 0.3, TransitionLinearization::Saltation, 3, 1);
    let (r2, p2) = solve(&a1, 0.3, TransitionLinearization::Saltation, 3, 2);
    assert_eq!(r1.cost.to_bits(), r2.cost.to_bits());
    let (t1, t2) = (p1.solver.trajectory(), p2.solver.trajectory());
    assert_eq!(t1.xs, t2.xs);
    assert_eq!(t1.us, t2.us);
    assert_eq!(t1.modes, t2.modes);
    assert_eq!(p1.solver.gains().K, p2.solver.gains().K);
}

/// `LineSearchSettings::early_stop`: a line-search rollout is abandoned once its partial cost
/// exceeds what acceptance allows. From 1.0 m/s (contact changes, many rejected step sizes) the
/// solve abandons rollouts, and every iterate, gain and cost is the same bits as without it.
#[test]
fn abandoning_hopeless_candidates_changes_no_bit_of_the_solve() {
    let a1 = A1::a1().unwrap();
    let run = |early_stop: bool| {
        let settings = ProblemSettings { max_iterations: 6, ..ProblemSettings::default() };
        let mut p = TrackingProblem::stand(&a1, &settings, pool(2)).unwrap();
        p.solver.settings.line_search.early_stop = early_stop;
        let mut x0 = p.stand.x;
        x0[NQ + 1] = 1.0;
        let r = p.solve(&x0, StanceSet::ALL4).unwrap();
        (r, p)
    };
    let (full, pf) = run(false);
    let (early, pe) = run(true);
    let abandoned = |r: &hilqr::SolveReport<StanceSet>| r.history.iter().map(|h| h.line_search.abandoned).sum::<usize>();
    let scored = |r: &hilqr::SolveReport<StanceSet>| r.history.iter().map(|h| h.line_search.scored).sum::<usize>();
    println!("abandoned {} of {} rollouts", abandoned(&early), scored(&early));
    assert_eq!(abandoned(&full), 0);
    assert!(abandoned(&early) > 0, "nothing was abandoned: the test cannot see a wrong bound");
    // Candidate by candidate: an abandoned one (NaN) was rejected in the full search, every
    // other one scored the same bits.
    for (hf, he) in full.history.iter().zip(&early.history) {
        assert_eq!(hf.line_search.scored, he.line_search.scored);
        for (f, e) in hf.line_search.as_slice().iter().zip(he.line_search.as_slice()) {
            assert_eq!(f.candidate, e.candidate);
            if e.cost.is_nan() && !f.cost.is_nan() {
                assert!(!f.accepted, "iteration {}: {:?} was abandoned but the full search accepts it at {}", hf.iteration, f.candidate, f.cost);
            } else {
                assert_eq!((f.cost.to_bits(), f.accepted), (e.cost.to_bits(), e.accepted), "iteration {}: {:?}", hf.iteration, f.candidate);
            }
        }
    }
    let trace =
        |r: &hilqr::SolveReport<StanceSet>| r.history.iter().map(|h| (h.cost.to_bits(), h.alpha.to_bits(), h.candidate, h.mu.to_bits())).collect::<Vec<_>>();
    assert_eq!(trace(&full), trace(&early));
    assert_eq!((full.status, full.cost.to_bits()), (early.status, early.cost.to_bits()));
    let (tf, te) = (pf.solver.trajectory(), pe.solver.trajectory());
    assert_eq!((&tf.xs, &tf.us, &tf.modes), (&te.xs, &te.us, &te.modes));
    assert_eq!(pf.solver.gains().K, pe.solver.gains().K);
}
