//! The staged parallel line search (`LineSearchSettings::first_batch`): the small step sizes
//! are rolled out only when the large ones are all rejected, and a solve still converges to
//! the one-batch solution.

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
