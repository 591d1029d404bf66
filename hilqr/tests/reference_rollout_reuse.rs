//! `LineSearchSettings::reuse_reference_rollout`: the MPC reference candidate is rolled out
//! once per solve and its rollout reused by every later line search of that solve. The solve
//! must be the same bits as with a fresh rollout each time, with fewer rollouts.

use hilqr::rollout::{BatchRollout, EventDrivenRollout, LinearPolicy, PolicyScratch, RolloutBuffer, RolloutError, RolloutShape, RolloutSpec};
use hilqr::solver::{LineSearchSettings, ReferenceCandidate};
use hilqr::system::Input;
use hilqr::systems::bouncing_ball::{table1_problem, table1_seed_force, table1_settings, BouncingBall, Table1Method};
use hilqr::systems::BallMode;
use hilqr::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The event-driven engine, counting its rollouts.
#[derive(Default)]
struct Counting(AtomicUsize);

impl BatchRollout<BallMode, 2, 2, 1> for Counting {
    type Workspace = ();

    fn create_workspace(&self, shape: &RolloutShape) -> Self::Workspace {
        <EventDrivenRollout as BatchRollout<BallMode, 2, 2, 1>>::create_workspace(&EventDrivenRollout, shape)
    }

    fn rollout<S>(
        &self,
        spec: &RolloutSpec<BallMode, 2>,
        policy: &LinearPolicy<'_, S, 2, 2, 1>,
        scratch: &mut PolicyScratch<BallMode, S::Data, 2>,
        workspace: &mut (),
        out: &mut RolloutBuffer<BallMode, 2, 1>,
    ) -> Result<(), RolloutError>
    where
        S: HybridSystem<2, 2, 1, Mode = BallMode> + Sync,
    {
        self.0.fetch_add(1, Ordering::Relaxed);
        EventDrivenRollout.rollout(spec, policy, scratch, workspace, out)
    }
}

/// Table I's one-bounce problem with the reference candidate set to `reference` (a solution of
/// the problem, as an MPC target is), solved with the parallel line search, staged so that most
/// line searches stop after their first batch.
type Reference = (Trajectory<BallMode, 2, 1>, hilqr::solver::Gains<2, 1>);

fn solve(reference: &Reference, reuse: bool, early_stop: bool) -> (SolveReport<BallMode>, Trajectory<BallMode, 2, 1>, usize) {
    let (problem, x0, seed) = table1_problem(1, 1, Table1Method::Xi);
    let cost = problem.cost;
    let (dt, _, mut st) = table1_settings(1, Table1Method::Xi);
    st.line_search = LineSearchSettings { first_batch: 2, reuse_reference_rollout: reuse, early_stop, ..LineSearchSettings::parallel(12) };
    let mut solver = Solver::with_rollout(BouncingBall::default(), cost, st, 0.0, dt, seed.len(), BallMode::Falling, Counting::default()).expect("solver");
    *solver.reference_candidate_mut() = ReferenceCandidate { traj: reference.0.clone(), gains: reference.1.clone(), enabled: true };
    let r = solver.solve(&x0, BallMode::Falling, &seed).expect("solve");
    (r, solver.trajectory().clone(), solver.rollout_engine().0.load(Ordering::Relaxed))
}

/// The reference: one iteration from a seed of another force (three bounces' worth), a
/// candidate the solve from the one-bounce seed rejects once it has improved on its seed.
fn reference() -> Reference {
    let (mut other, x0, _) = table1_problem(1, 1, Table1Method::Xi);
    other.settings.line_search = LineSearchSettings::parallel(12);
    other.settings.max_iterations = 1;
    let seed = vec![Input::<1>::new(table1_seed_force(1, 3)); other.horizon()];
    other.solve(&x0, BallMode::Falling, &seed).expect("reference solve");
    (other.trajectory().clone(), other.gains().clone())
}

#[test]
fn a_reused_reference_rollout_gives_the_same_solve_with_fewer_rollouts() {
    // Without early stop every candidate's cost is recorded, so the line-search records
    // compare bit for bit too.
    let reference = reference();
    let (fresh, fresh_traj, fresh_rollouts) = solve(&reference, false, false);
    let (kept, kept_traj, kept_rollouts) = solve(&reference, true, false);
    assert!(fresh.iterations >= 3, "too short a solve to test reuse: {:?}", fresh.status);
    // The same bits: every iteration's cost, step and line-search record, and the solution.
    assert_eq!(fresh.history.len(), kept.history.len());
    for (a, b) in fresh.history.iter().zip(&kept.history) {
        assert_eq!((a.cost.to_bits(), a.alpha.to_bits(), a.candidate), (b.cost.to_bits(), b.alpha.to_bits(), b.candidate), "iteration {}", a.iteration);
        let (la, lb) = (a.line_search.as_slice(), b.line_search.as_slice());
        assert_eq!(la.len(), lb.len(), "iteration {}", a.iteration);
        for (ca, cb) in la.iter().zip(lb) {
            assert_eq!((ca.candidate, ca.cost.to_bits(), ca.accepted), (cb.candidate, cb.cost.to_bits(), cb.accepted), "iteration {}", a.iteration);
        }
    }
    assert_eq!(fresh_traj.xs, kept_traj.xs);
    assert_eq!(fresh_traj.us, kept_traj.us);
    // One reference rollout per line search without reuse, one per solve with it.
    let searches = fresh.history.iter().filter(|r| !r.line_search.as_slice().is_empty()).count();
    let with_reference = fresh.history.iter().filter(|r| r.line_search.as_slice().iter().any(|c| c.candidate == hilqr::rollout::Candidate::Reference)).count();
    assert_eq!(with_reference, searches, "every line search scores the reference");
    assert_eq!(fresh_rollouts - kept_rollouts, searches - 1, "rollouts: {fresh_rollouts} fresh, {kept_rollouts} kept over {searches} line searches");
}

#[test]
fn with_early_stop_the_kept_reference_runs_to_the_end_and_the_iterates_do_not_change() {
    let reference = reference();
    let (fresh, fresh_traj, fresh_rollouts) = solve(&reference, false, true);
    let (kept, kept_traj, kept_rollouts) = solve(&reference, true, true);
    let costs = |r: &SolveReport<BallMode>| r.history.iter().map(|h| (h.cost.to_bits(), h.candidate)).collect::<Vec<_>>();
    assert_eq!(costs(&fresh), costs(&kept));
    assert_eq!(fresh_traj.us, kept_traj.us);
    let searches = fresh.history.iter().filter(|r| !r.line_search.as_slice().is_empty()).count();
    assert_eq!(fresh_rollouts - kept_rollouts, searches - 1, "rollouts: {fresh_rollouts} fresh, {kept_rollouts} kept over {searches} line searches");
    // Kept, the reference is scored in full in every line search (never abandoned).
    for h in &kept.history {
        if let Some(c) = h.line_search.as_slice().iter().find(|c| c.candidate == hilqr::rollout::Candidate::Reference) {
            assert!(c.cost.is_finite(), "iteration {}: the kept reference was abandoned", h.iteration);
        }
    }
}
