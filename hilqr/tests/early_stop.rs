//! Early termination of hopeless line-search candidates (`LineSearchSettings::early_stop`,
//! `hilqr::rollout::budget`): a candidate is abandoned only when its partial cost already
//! exceeds what the acceptance test allows, so a run with it is the same bits as a run without
//! it, and it does abandon rollouts.

use hilqr::solver::line_search::{acceptance_limit, accepts};
use hilqr::solver::LineSearchSettings;
use hilqr::systems::ball_mpc::{run_ball_mpc, vi_a_reference, BallMpcConfig, BallMpcRun};

/// `reuse` off by default here: a kept reference rollout is never abandoned, and in this MPC
/// the reference is most of what early stop abandons.
fn run_with(early_stop: bool, reuse_reference_rollout: bool, threads: usize) -> BallMpcRun {
    let reference = vi_a_reference().expect("target");
    let ls = LineSearchSettings { early_stop, reuse_reference_rollout, ..LineSearchSettings::parallel(12) };
    let cfg = BallMpcConfig { steps: 300, line_search: ls, ..BallMpcConfig::vi_a(true) };
    let pool = std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool"));
    run_ball_mpc(&cfg, &reference, Some(pool)).expect("run")
}

fn run(early_stop: bool, threads: usize) -> BallMpcRun {
    run_with(early_stop, false, threads)
}

fn bits(r: &BallMpcRun) -> Vec<u64> {
    r.xs.iter().flat_map(|x| x.iter().map(|v| v.to_bits())).chain(r.us.iter().map(|u| u.to_bits())).chain(r.solves.iter().map(|s| s.cost.to_bits())).collect()
}

#[test]
fn abandoning_hopeless_candidates_changes_no_bit_of_the_closed_loop() {
    let full = run(false, 2);
    let early = run(true, 2);
    let abandoned: usize = early.solves.iter().map(|s| s.abandoned).sum();
    assert_eq!(full.solves.iter().map(|s| s.abandoned).sum::<usize>(), 0, "nothing is abandoned with early_stop off");
    eprintln!("abandoned {abandoned} of {}", early.solves.len());
    assert!(abandoned > 0, "the run abandoned no candidate: the test would not see a wrong bound");
    assert_eq!(bits(&full), bits(&early), "states, inputs and solve costs differ ({abandoned} rollouts abandoned)");
    assert_eq!(
        full.solves.iter().map(|s| (s.status, s.iterations)).collect::<Vec<_>>(),
        early.solves.iter().map(|s| (s.status, s.iterations)).collect::<Vec<_>>()
    );
    // The budget depends only on each candidate: the same bits on one thread.
    assert_eq!(bits(&run(true, 1)), bits(&early));
    // With the reference rolled out once per solve (the default) as well.
    assert_eq!(bits(&run_with(true, true, 2)), bits(&full));
}

#[test]
fn a_cost_above_the_acceptance_limit_is_always_rejected() {
    for &(j0, expected, ratio) in &[(10.0, 2.0, 0.1), (10.0, 0.0, 0.1), (10.0, -3.0, 0.1), (1e-9, 1e-10, 0.5), (5e6, 1e3, 0.1), (3.0, 2.9, 1.0)] {
        let limit: f64 = acceptance_limit(j0, expected, ratio);
        assert!(limit >= j0 - ratio * expected.max(0.0), "the limit is never below the exact threshold");
        for c in [limit, limit * (1.0 + 1e-12) + 1e-300, limit + 1.0, 2.0 * limit.abs() + 1.0] {
            if c > limit {
                assert!(!accepts(j0, c, expected, ratio), "J0 {j0}, expected {expected}, ratio {ratio}: {c} above the limit {limit} was accepted");
            }
        }
        // And just below the exact threshold it is accepted (the limit is not a looser test).
        let exact = j0 - ratio * expected.max(0.0);
        let below = exact - 1e-6 * j0.abs();
        assert!(accepts(j0, below, expected, ratio) && below <= limit);
    }
    assert!(!acceptance_limit(f64::NAN, 1.0, 0.1).is_finite() && !acceptance_limit(f64::INFINITY, 1.0, 0.1).is_finite());
}
