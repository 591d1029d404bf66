//! The staged parallel line search (`LineSearchSettings::first_batch`): the small step sizes
//! are rolled out only when the large ones are all rejected, and a solve still converges to
//! the one-batch solution; a first batch that accepts only α = 0 or the reference goes on to
//! the small step sizes.

use hilqr::solver::LineSearchSettings;
use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
use hilqr::*;

fn solve(first_batch: usize) -> (SolveReport<hilqr::systems::BallMode>, usize) {
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    solver.settings.line_search = LineSearchSettings { first_batch, ..LineSearchSettings::parallel(12) };
    let r = solver.solve(&x0, hilqr::systems::BallMode::Falling, &seed).expect("solve");
    (r, solver.last_candidates().len())
}

#[test]
fn a_staged_search_converges_to_the_one_batch_solution() {
    let (all, _) = solve(0);
    let (staged, last) = solve(3);
    assert_eq!(all.status, SolveStatus::Converged);
    assert_eq!(staged.status, SolveStatus::Converged);
    assert!((staged.cost - all.cost).abs() <= 1e-3 * all.cost, "staged {} vs one batch {}", staged.cost, all.cost);
    // The last line search accepted in its first batch (3 step sizes + α = 0) or needed the
    // second (the 9 remaining step sizes alone): never all 13 at once.
    assert!(last == 4 || last == 9, "last batch had {last} candidates");
}

/// A first batch that accepts only α = 0 or the reference has not searched: the small step
/// sizes follow, and the winner is the cheapest accepted over both batches. The reference
/// candidate here is the one-batch solution, far cheaper than the seed, and the first step
/// size is α = 8, an overshoot that the first batch (α = 8, α = 0, the reference) rejects
/// while it accepts the reference.
#[test]
fn a_first_batch_that_accepts_only_the_reference_or_alpha_zero_goes_on_to_the_small_steps() {
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    solver.settings.line_search = LineSearchSettings::parallel(12);
    solver.solve(&x0, hilqr::systems::BallMode::Falling, &seed).expect("one-batch solve");
    let (traj, gains) = (solver.trajectory().clone(), solver.gains().clone());
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    solver.settings.line_search = LineSearchSettings { first_batch: 1, alpha_init: 8.0, ..LineSearchSettings::parallel(12) };
    *solver.reference_candidate_mut() = hilqr::solver::ReferenceCandidate { traj, gains, enabled: true };
    let r = solver.solve(&x0, hilqr::systems::BallMode::Falling, &seed).expect("staged solve");
    let mut fallbacks = 0;
    for rec in r.history[1..].iter().filter(|rec| rec.candidate.is_some()) {
        let ls = rec.line_search.as_slice();
        // First batch: α = 8, α = 0, the reference.
        let stepped = ls[0].accepted;
        assert_eq!(ls.len(), if stepped { 3 } else { 14 }, "iteration {}: {ls:?}", rec.iteration);
        if !stepped && ls[1..3].iter().any(|o| o.accepted) {
            fallbacks += 1;
        }
        let best = ls.iter().filter(|o| o.accepted).min_by(|a, b| a.cost.total_cmp(&b.cost)).unwrap();
        assert_eq!(Some(best.candidate), rec.candidate, "iteration {}", rec.iteration);
    }
    assert!(fallbacks >= 1, "no iteration accepted only α = 0 or the reference in its first batch: the test does not test that");
}
