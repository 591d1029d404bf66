//! `SolverSettings::stop_on_rejection`: a solve ends at its first line search that accepts
//! nothing, with that iteration's iterate, instead of raising μ and searching again.

use hilqr::solver::LineSearchSettings;
use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
use hilqr::*;

fn solve(stop_on_rejection: bool) -> SolveReport<hilqr::systems::BallMode> {
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    // No convergence test: the solve runs until its line searches fail.
    solver.settings.convergence_tol = 0.0;
    solver.settings.max_iterations = 100;
    solver.settings.line_search = LineSearchSettings::parallel(4);
    solver.settings.stop_on_rejection = stop_on_rejection;
    solver.solve(&x0, hilqr::systems::BallMode::Falling, &seed).expect("solve")
}

#[test]
fn a_solve_stops_at_its_first_rejected_line_search() {
    let retrying = solve(false);
    let first_rejection = retrying.history[1..].iter().position(|r| r.candidate.is_none()).map(|i| i + 1).expect("a rejected line search");
    assert!(retrying.history.len() > first_rejection + 1, "the default solve searches again after a rejection (else this tests nothing)");
    let stopping = solve(true);
    assert_eq!(stopping.status, SolveStatus::LineSearchFailed);
    assert_eq!(stopping.history.len(), first_rejection + 1, "history {:?}", stopping.history.iter().map(|r| r.candidate).collect::<Vec<_>>());
    assert!(stopping.history.last().unwrap().candidate.is_none());
    // Up to the rejection the two solves are the same.
    assert_eq!(stopping.cost, retrying.history[first_rejection].cost);
}
