//! Each iteration's record of its line search (`IterationRecord::line_search`, the cost
//! against step size of the paper's Fig. 2): every scored candidate in order, with its cost,
//! expected reduction and verdict, and the winner among them.

use hilqr::rollout::Candidate;
use hilqr::solver::{CandidateOutcome, LineSearchSettings};
use hilqr::systems::bouncing_ball::{table1_problem, Table1Method};
use hilqr::systems::BallMode;
use hilqr::*;

fn solve(settings: LineSearchSettings) -> SolveReport<BallMode> {
    let (mut solver, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    solver.settings.line_search = settings;
    solver.solve(&x0, BallMode::Falling, &seed).expect("solve")
}

fn alpha(o: &CandidateOutcome) -> f64 {
    match o.candidate {
        Candidate::Step(a) => a,
        Candidate::Reference => f64::NAN,
    }
}

#[test]
fn a_parallel_search_records_every_candidate_and_the_winner_is_the_cheapest_accepted() {
    let r = solve(LineSearchSettings::parallel(12));
    assert!(r.history[0].line_search.as_slice().is_empty(), "the seed has no line search");
    let mut accepted_iterations = 0;
    for rec in &r.history[1..] {
        let ls = rec.line_search.as_slice();
        if rec.candidate.is_none() {
            // Converged (no line search) or rejected (all scored, none accepted).
            assert!(ls.is_empty() || ls.iter().all(|o| !o.accepted), "iteration {}: {ls:?}", rec.iteration);
            continue;
        }
        accepted_iterations += 1;
        assert_eq!(ls.len(), 13, "12 step sizes and α = 0 in one batch");
        assert_eq!(rec.line_search.scored, 13);
        assert_eq!(alpha(&ls[0]), 1.0, "largest step first");
        assert_eq!(alpha(&ls[12]), 0.0);
        for w in ls[..12].windows(2) {
            assert!(alpha(&w[1]) < alpha(&w[0]));
            assert!(w[0].expected > 0.0, "a descent direction promises a reduction: {w:?}");
        }
        let best = ls.iter().filter(|o| o.accepted).min_by(|a, b| a.cost.total_cmp(&b.cost)).expect("an accepted candidate");
        assert_eq!(Some(best.candidate), rec.candidate, "iteration {}", rec.iteration);
        assert!((best.cost - rec.cost).abs() <= 1e-9 * rec.cost.abs().max(1.0), "the winner's cost {} is the iterate's {}", best.cost, rec.cost);
    }
    assert!(accepted_iterations >= 2, "{accepted_iterations} accepted iterations");
}

#[test]
fn a_backtracking_search_records_its_rejected_tries_before_the_accepted_one() {
    let r = solve(LineSearchSettings::default());
    let mut accepted = 0;
    for rec in r.history[1..].iter().filter(|rec| rec.candidate.is_some()) {
        let ls = rec.line_search.as_slice();
        let (last, tries) = ls.split_last().expect("a try");
        assert!(last.accepted && Some(last.candidate) == rec.candidate, "{ls:?}");
        assert!(tries.iter().all(|o| !o.accepted));
        accepted += 1;
        for w in ls.windows(2) {
            assert!(alpha(&w[1]) < alpha(&w[0]));
        }
    }
    assert!(accepted >= 2, "{accepted} accepted iterations");
}

#[test]
fn a_staged_search_records_the_second_batch_after_the_first() {
    let r = solve(LineSearchSettings { first_batch: 3, ..LineSearchSettings::parallel(12) });
    for rec in r.history[1..].iter().filter(|rec| rec.candidate.is_some()) {
        let n = rec.line_search.as_slice().len();
        // First batch: 3 step sizes + α = 0; when all four are rejected, the other 9 after them.
        assert!(n == 4 || n == 13, "iteration {} scored {n}", rec.iteration);
        if n == 13 {
            assert!(rec.line_search.as_slice()[..4].iter().all(|o| !o.accepted));
        }
    }
}
