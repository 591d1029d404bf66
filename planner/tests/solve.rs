//! Offline HiLQR on the A1 through the simulator rollout engine: the solve lowers the cost,
//! Ξ ends at or below D_xR after a 1 m/s lateral start (the paper's ordering, Table I), and the
//! result is bit-identical on 1 and 2 rollout threads.

use dynamics::StanceSet;
use hilqr::TransitionLinearization;
use planner::{ProblemSettings, StandProblem, A1};
use robot::NQ;
use std::sync::Arc;

fn pool(threads: usize) -> Option<Arc<rayon::ThreadPool>> {
    Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()))
}

fn solve(a1: &A1, vy: f64, transition: TransitionLinearization, iterations: usize, threads: usize) -> (hilqr::SolveReport<StanceSet>, StandProblem) {
    let settings = ProblemSettings { transition, max_iterations: iterations, ..ProblemSettings::default() };
    let mut p = StandProblem::new(a1, &settings, pool(threads)).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = vy;
    let r = p.solve(&x0, StanceSet::ALL4).unwrap();
    (r, p)
}

#[test]
fn a_lateral_start_at_0p3_m_s_is_brought_back_toward_the_stand() {
    let a1 = A1::a1().unwrap();
    let (r, _) = solve(&a1, 0.3, TransitionLinearization::Saltation, 6, 2);
    let seed = r.history[0].cost;
    // Measured (release, 2026-12-16): 29.9 → 8.50 in 6 iterations.
    assert!(r.cost < 0.35 * seed, "cost {} from seed {seed}", r.cost);
    assert!(r.history.iter().any(|h| h.alpha >= 0.5 && h.candidate.is_some()), "full Newton-like steps are accepted: {:?}", r.history);
}

#[test]
fn saltation_ends_at_or_below_the_reset_jacobian_after_a_1_m_s_start() {
    let a1 = A1::a1().unwrap();
    let (xi, _) = solve(&a1, 1.0, TransitionLinearization::Saltation, 6, 2);
    let (dxr, _) = solve(&a1, 1.0, TransitionLinearization::ResetJacobian, 6, 2);
    // Measured (release, 2026-12-16): seed 42 289, Ξ 3 215, D_xR 18 841.
    assert!(xi.cost < 0.2 * xi.history[0].cost, "Ξ lowers the cost: {} from {}", xi.cost, xi.history[0].cost);
    assert!(xi.cost <= dxr.cost, "Ξ {} vs D_xR {}", xi.cost, dxr.cost);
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
