//! HiLQR MPC (Sec. IV, VI-A): the VI-A experiment's convergence claim, the line search's
//! determinism (parallel = serial given the same candidates; 1 thread = 2 threads = no pool,
//! bit for bit), the wall-clock budget, cancellation and the improved-iterate hook, and that
//! a custom batch-rollout engine is what the line search actually calls.

use hilqr::rollout::{BatchRollout, EventDrivenRollout, LinearPolicy, PolicyBatch, PolicyScratch, RolloutBuffer, RolloutError, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::solver::{CancelReason, LineSearchSelection, LineSearchSettings};
use hilqr::systems::ball_mpc::{run_ball_mpc, vi_a_reference, BallMpcConfig};
use hilqr::systems::bouncing_ball::{table1_problem, table1_settings, Table1Method};
use hilqr::systems::{BallMode, BouncingBall};
use hilqr::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

fn pool(threads: usize) -> Arc<rayon::ThreadPool> {
    Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool"))
}

fn bits<const NX: usize, const NU: usize>(t: &Trajectory<BallMode, NX, NU>) -> Vec<u64> {
    t.xs.iter().flat_map(|x| x.iter().map(|v| v.to_bits())).chain(t.us.iter().flat_map(|u| u.iter().map(|v| v.to_bits()))).chain([t.cost.to_bits()]).collect()
}

#[test]
fn vi_a_with_the_hybrid_cost_update_every_step_converges_and_without_it_many_do_not() {
    let reference = vi_a_reference().expect("target");
    // The target has exactly one bounce (impact, then rising to 2.5 m).
    assert_eq!(reference.trajectory().all_events().filter(|(_, e)| e.from == BallMode::Falling).count(), 1);
    let with = run_ball_mpc(&BallMpcConfig::vi_a(true), &reference, None).expect("run");
    let without = run_ball_mpc(&BallMpcConfig::vi_a(false), &reference, None).expect("run");
    assert_eq!(with.solves.len(), 1001);
    assert_eq!(with.unconverged(), 0, "unconverged steps with the update: {:?}", with.solves.iter().enumerate().filter(|(_, s)| s.status != SolveStatus::Converged).map(|(i, _)| i).collect::<Vec<_>>());
    assert!(without.unconverged() >= 20, "without the update only {} steps failed", without.unconverged());
    // Without the update the horizon's cost is dominated by the impact-timing mismatch.
    let peak_cost = |r: &hilqr::systems::ball_mpc::BallMpcRun| r.solves[450..600].iter().map(|s| s.cost).fold(0.0, f64::max);
    assert!(peak_cost(&without) > 5.0 * peak_cost(&with), "{} vs {}", peak_cost(&without), peak_cost(&with));
    // The closed loop ends on the target's own end state after 1 s.
    let end = with.xs[1000];
    let target_end = reference.trajectory().xs[1000];
    assert!((end[0] - target_end[0]).abs() < 0.05 && (end[1] - target_end[1]).abs() < 0.2, "{end:?} vs {target_end:?}");
}

#[test]
fn vi_a_without_the_hybrid_cost_update_the_peak_input_near_the_impact_is_larger() {
    // Fig. 8: without the update the gradient of the mismatched knots (ball still falling,
    // target already rising) drives the plan to flip the velocity before the impact.
    let reference = vi_a_reference().expect("target");
    let with = run_ball_mpc(&BallMpcConfig::vi_a(true), &reference, None).expect("run");
    let without = run_ball_mpc(&BallMpcConfig::vi_a(false), &reference, None).expect("run");
    let (p_with, p_without) = (with.peak_input_near_impact(0.1), without.peak_input_near_impact(0.1));
    assert!(p_without > 2.0 * p_with, "peak |u| within ±0.1 s of the impact: without {p_without} N, with {p_with} N");
    // Before the impact enters the horizon both variants apply the same inputs (the update only
    // changes knots whose mode differs from the target's).
    let entry = (with.target_impact / with.target.dt) as usize - BallMpcConfig::vi_a(true).horizon;
    assert_eq!(with.us[..entry - 5], without.us[..entry - 5]);
}

fn parallel_settings(selection: LineSearchSelection, extras: bool) -> LineSearchSettings {
    LineSearchSettings { selection, include_zero_step: extras, include_reference: extras, ..LineSearchSettings::parallel(12) }
}

#[test]
fn parallel_first_accepted_equals_serial_backtracking_bit_for_bit() {
    for (opt, seed) in [(1, 1), (1, 3), (3, 3)] {
        let (mut serial, x0, u) = table1_problem(opt, seed, Table1Method::Xi);
        let rs = serial.solve(&x0, BallMode::Falling, &u).expect("solve");
        let (mut par, _, _) = table1_problem(opt, seed, Table1Method::Xi);
        par.settings.line_search = parallel_settings(LineSearchSelection::FirstAccepted, false);
        par.set_thread_pool(Some(pool(2)));
        let rp = par.solve(&x0, BallMode::Falling, &u).expect("solve");
        assert_eq!(rs.status, rp.status);
        assert_eq!(rs.iterations, rp.iterations);
        assert_eq!(bits(serial.trajectory()), bits(par.trajectory()), "row {opt}-{seed}");
    }
}

#[test]
fn parallel_line_search_is_bit_identical_with_no_pool_one_and_two_threads() {
    let run = |p: Option<Arc<rayon::ThreadPool>>| {
        let (mut s, x0, u) = table1_problem(3, 3, Table1Method::Xi);
        s.settings.line_search = parallel_settings(LineSearchSelection::BestAccepted, true);
        s.set_thread_pool(p);
        let r = s.solve(&x0, BallMode::Falling, &u).expect("solve");
        (r.status, r.iterations, bits(s.trajectory()))
    };
    let a = run(None);
    let b = run(Some(pool(1)));
    let c = run(Some(pool(2)));
    assert_eq!(a.0, SolveStatus::Converged);
    assert_eq!(a, b);
    assert_eq!(a, c);
    // And a short MPC run (warm starts, the reference candidate) on 1 vs 2 threads.
    let reference = vi_a_reference().expect("target");
    let cfg = BallMpcConfig { steps: 40, ..BallMpcConfig::vi_a(true) };
    let r1 = run_ball_mpc(&cfg, &reference, Some(pool(1))).expect("run");
    let r2 = run_ball_mpc(&cfg, &reference, Some(pool(2))).expect("run");
    let flat = |r: &hilqr::systems::ball_mpc::BallMpcRun| r.xs.iter().flat_map(|x| x.iter().map(|v| v.to_bits())).chain(r.us.iter().map(|u| u.to_bits())).collect::<Vec<_>>();
    assert_eq!(flat(&r1), flat(&r2));
}

#[test]
fn best_accepted_never_costs_more_than_first_accepted_in_one_line_search() {
    let (dt, _, mut st) = table1_settings(1, Table1Method::Xi);
    st.max_iterations = 1;
    let solve = |selection| {
        let (mut s, x0, u) = table1_problem(1, 3, Table1Method::Xi);
        s.settings = SolverSettings { line_search: parallel_settings(selection, true), ..st };
        s.solve(&x0, BallMode::Falling, &u).expect("solve").cost
    };
    let _ = dt;
    assert!(solve(LineSearchSelection::BestAccepted) <= solve(LineSearchSelection::FirstAccepted));
}

#[test]
fn a_solve_ends_within_its_wall_clock_budget_with_its_best_iterate() {
    // 3-3 "No Ext." runs its full iteration cap without converging. Unbudgeted first, in the same
    // process, to scale the bound: the budgeted solve must stop after at most the budget plus a
    // few iterations (one may be in flight when the budget expires; slack for a loaded machine),
    // which is a small fraction of the unbudgeted solve — a solver that ignored its budget fails.
    let (mut s, x0, u) = table1_problem(3, 3, Table1Method::NoExtension);
    let full = s.solve(&x0, BallMode::Falling, &u).expect("solve");
    assert_ne!(full.status, SolveStatus::Converged, "the problem must not converge on its own");
    let per_iteration = full.solve_time / full.iterations.max(1) as u32;
    let budget = full.solve_time / 10;
    let (mut s, x0, u) = table1_problem(3, 3, Table1Method::NoExtension);
    s.settings.time_budget = Some(budget);
    let r = s.solve(&x0, BallMode::Falling, &u).expect("solve");
    eprintln!(
        "unbudgeted: {} iterations in {:?} ({per_iteration:?} each); budget {budget:?}: {} iterations in {:?}",
        full.iterations, full.solve_time, r.iterations, r.solve_time
    );
    assert_eq!(r.status, SolveStatus::TimeBudget);
    let bound = budget + 3 * per_iteration;
    assert!(bound < full.solve_time / 2, "the bound {bound:?} must be tighter than the unbudgeted solve {:?}", full.solve_time);
    assert!(r.solve_time <= bound, "budget {budget:?} overrun: {:?} (bound {bound:?})", r.solve_time);
    assert!(r.iterations < full.iterations, "{} iterations, as many as without a budget", r.iterations);
    assert!(r.cost <= r.history[0].cost);
}

#[test]
fn every_improved_iterate_reaches_the_callback_and_an_explicit_cancel_stops_the_solve() {
    let (mut s, x0, u) = table1_problem(3, 3, Table1Method::Xi);
    let costs = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&costs);
    s.set_iterate_callback(Some(Box::new(move |it: &solver::ImprovedIterate<'_, BallMode, 2, 2, 1>| {
        assert_eq!(it.cost, it.trajectory.cost);
        sink.lock().unwrap().push(it.cost);
    })));
    let r = s.solve(&x0, BallMode::Falling, &u).expect("solve");
    let seen = costs.lock().unwrap().clone();
    let accepted: Vec<f64> = r.history.iter().filter(|h| h.candidate.is_some()).map(|h| h.cost).collect();
    assert!(!seen.is_empty());
    assert_eq!(seen, accepted);
    assert!(seen.windows(2).all(|w| w[1] < w[0]), "improved iterates must improve: {seen:?}");
    // Cancel from inside the hook after the first improvement (the operator's button).
    let (mut s, x0, u) = table1_problem(3, 3, Table1Method::Xi);
    let token = s.cancel_token();
    s.set_iterate_callback(Some(Box::new(move |_: &solver::ImprovedIterate<'_, BallMode, 2, 2, 1>| token.cancel(CancelReason::Operator))));
    let r = s.solve(&x0, BallMode::Falling, &u).expect("solve");
    assert_eq!(r.status, SolveStatus::Cancelled);
    assert_eq!(r.iterations, 1);
    // A new solve clears the request.
    s.set_iterate_callback(None);
    assert_eq!(s.solve(&x0, BallMode::Falling, &u).expect("solve").status, SolveStatus::Converged);
}

/// Delegates to the event-driven engine and counts what the solver asked for.
#[derive(Default)]
struct CountingRollout {
    batches: AtomicUsize,
    rollouts: AtomicUsize,
}

impl BatchRollout<BallMode, 2, 2, 1> for CountingRollout {
    type Workspace = ();
    fn create_workspace(&self, _: &RolloutShape) {}
    fn rollout<S>(&self, spec: &RolloutSpec<BallMode, 2>, policy: &LinearPolicy<'_, S, 2, 2, 1>, scratch: &mut PolicyScratch<BallMode, S::Data, 2>, ws: &mut (), out: &mut RolloutBuffer<BallMode, 2, 1>) -> Result<(), RolloutError>
    where
        S: HybridSystem<2, 2, 1, Mode = BallMode> + Sync,
    {
        self.rollouts.fetch_add(1, Ordering::Relaxed);
        BatchRollout::<BallMode, 2, 2, 1>::rollout(&EventDrivenRollout, spec, policy, scratch, ws, out)
    }
    fn rollout_batch<S>(&self, pool: Option<&rayon::ThreadPool>, spec: &RolloutSpec<BallMode, 2>, batch: &PolicyBatch<'_, S, 2, 2, 1>, slots: &mut [RolloutSlot<BallMode, S::Data, (), 2, 1>])
    where
        S: HybridSystem<2, 2, 1, Mode = BallMode> + Sync,
    {
        self.batches.fetch_add(1, Ordering::Relaxed);
        let job = |(i, slot): (usize, &mut RolloutSlot<BallMode, S::Data, (), 2, 1>)| {
            slot.status = self.rollout(spec, &batch.policy(i), &mut slot.policy_scratch, &mut slot.workspace, &mut slot.buffer);
        };
        match pool {
            Some(p) => p.install(|| rayon::iter::ParallelIterator::for_each(rayon::iter::IndexedParallelIterator::enumerate(rayon::iter::IntoParallelRefMutIterator::par_iter_mut(slots)), job)),
            None => slots.iter_mut().enumerate().for_each(job),
        }
    }
}

#[test]
fn a_custom_batch_rollout_is_what_the_line_search_uses() {
    let (_, x0, u) = table1_problem(1, 1, Table1Method::Xi);
    let (dt, r, st) = table1_settings(1, Table1Method::Xi);
    let cost = InputEffortCost { r: nalgebra::Matrix1::new(r), q_terminal: nalgebra::Matrix2::identity() * 100.0, x_des: nalgebra::Vector2::new(1.0, 0.0), per_transition: 0.0 };
    let st = SolverSettings { line_search: LineSearchSettings::parallel(12), ..st };
    let mut sut = Solver::with_rollout(BouncingBall::default(), cost, st, 0.0, dt, 1000, BallMode::Falling, CountingRollout::default()).expect("valid");
    sut.set_thread_pool(Some(pool(2)));
    let report = sut.solve(&x0, BallMode::Falling, &u).expect("solve");
    assert_eq!(report.status, SolveStatus::Converged);
    let engine = sut.rollout_engine();
    let batches = engine.batches.load(Ordering::Relaxed);
    let rollouts = engine.rollouts.load(Ordering::Relaxed);
    // One batch per line search (every iteration but the converged last one), 13 rollouts each.
    assert_eq!(batches, report.iterations - 1);
    assert_eq!(rollouts, 13 * batches);
    // Same answer as the default engine.
    let (mut default, _, _) = table1_problem(1, 1, Table1Method::Xi);
    default.settings.line_search = LineSearchSettings::parallel(12);
    default.solve(&x0, BallMode::Falling, &u).expect("solve");
    assert_eq!(bits(default.trajectory()), bits(sut.trajectory()));
}

#[test]
fn shifting_the_horizon_rotates_the_buffers_and_recounts_transitions() {
    let (mut s, x0, u) = table1_problem(1, 1, Table1Method::Xi);
    s.solve(&x0, BallMode::Falling, &u).expect("solve");
    let before = s.trajectory().clone();
    let impact = before.all_events().next().expect("one bounce").0;
    s.shift_horizon(10);
    let after = s.trajectory();
    assert_eq!(after.xs[0], before.xs[10]);
    assert_eq!(after.us[5], before.us[15]);
    assert_eq!(after.events[impact - 10], before.events[impact]);
    assert_eq!(after.transitions_before[impact - 10], 0);
    assert_eq!(after.transitions_before[impact - 9], 1);
    assert!((after.t0 - 10.0 * before.dt).abs() < 1e-15);
    assert_eq!(s.gains().K[0], {
        let (mut s2, _, _) = table1_problem(1, 1, Table1Method::Xi);
        s2.solve(&x0, BallMode::Falling, &u).expect("solve");
        s2.gains().K[10]
    });
}

#[test]
fn the_hybrid_update_compares_a_late_impact_with_the_forward_extension_of_the_same_mode() {
    let sut = vi_a_reference().expect("target");
    let target = sut.trajectory();
    let (e, ev) = target.all_events().find(|(_, e)| e.from == BallMode::Falling).expect("impact");
    let i = e + 5; // 5 ms after the target's impact
    assert_eq!(target.modes[i], BallMode::Rising);
    // Without the update, or in the target's own mode: the knot itself.
    assert_eq!(sut.target(i, BallMode::Falling, false, 0.1).0, target.xs[i]);
    assert_eq!(sut.target(i, BallMode::Rising, true, 0.1).0, target.xs[i]);
    // With it: the pre-impact state flowed on with the impact step's input held (below ground,
    // still falling), weighted like the pre-impact segment.
    let (x, u, w) = sut.target(i, BallMode::Falling, true, 0.1);
    let ball = BouncingBall::default();
    let a = (target.us[e][0] - ball.mass * ball.gravity) / ball.mass;
    let h = target.time(i) - ev.t;
    assert!((x[0] - (ev.x_minus[0] + ev.x_minus[1] * h + 0.5 * a * h * h)).abs() < 1e-9);
    assert!((x[1] - (ev.x_minus[1] + a * h)).abs() < 1e-9);
    assert_eq!((u, w), (target.us[e], e));
    // Beyond max_extension the update falls back to the knot.
    assert_eq!(sut.target(i, BallMode::Falling, true, 0.001).0, target.xs[i]);
}

#[test]
fn the_tracking_gains_are_the_knots_own_after_a_backward_pass_and_the_rolled_out_ones_after_a_new_iterate() {
    let (mut s, x0, u) = table1_problem(1, 1, Table1Method::Xi);
    s.settings.extension = hilqr::ExtensionRule::ByMode;
    s.solve(&x0, BallMode::Falling, &u).expect("solve");
    // Converged: the last backward pass was linearised at the solution.
    assert!((0..s.horizon()).all(|k| s.tracking_gain_knot(k) == k));
    // A warm start from lower down impacts earlier and follows the backward extension; with no
    // iteration after it, the gains are still the previous solution's.
    s.settings.max_iterations = 0;
    let mut lower = x0;
    lower[0] *= 0.8;
    s.solve_warm(&lower, BallMode::Falling).expect("warm");
    let rolled: Vec<usize> = (0..s.horizon()).map(|k| s.reference_rollout().gain_knots[k]).collect();
    assert!(rolled.iter().enumerate().any(|(k, &g)| g != k), "the test needs an extension to be followed");
    assert!((0..s.horizon()).all(|k| s.tracking_gain_knot(k) == rolled[k]));
    s.compute_gains().expect("gains");
    assert!((0..s.horizon()).all(|k| s.tracking_gain_knot(k) == k));
}
