//! Solve times of HiLQR MPC on the recorded trot, in-process: warm-started solves every knot
//! from the gait's own states (no plant), for a few settings. A quick way to see what a walking
//! lock-step run will cost before running the stack.
//!
//!   cargo run --release -p planner_process --example gait_solve_time -- [--knots 200] [--variant NAME] [--json]
//!
//! Per variant it also counts what the line searches rolled out: candidates scored per
//! iteration, the share of iterations whose first batch accepted no step (so the smaller step
//! sizes were rolled out too) and the share of rollouts abandoned over their budget.

use dynamics::StanceSet;
use planner::{Mpc, MpcSettings, ProblemSettings, A1};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let knots: usize = args.iter().position(|a| a == "--knots").and_then(|i| args.get(i + 1)).and_then(|s| s.parse().ok()).unwrap_or(200);
    let only: Option<&String> = args.iter().position(|a| a == "--variant").and_then(|i| args.get(i + 1));
    let a1 = A1::a1().expect("model");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gait_reference/refs/trot_0p2.json");
    let gait = planner_process::gait::load(&path, 0.01).expect("gait");
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool"));
    // (name, horizon, iterations, step sizes, first batch, substeps, α = 0 rolled out); the
    // first is the walking stack's lock-step set-up (planner_process/config/walk.toml).
    let variants: [(&str, usize, usize, usize, usize, usize, bool); 6] = [
        ("walk (fb2 1ms a0)", 50, 4, 12, 2, 10, true),
        ("fb2 1ms no-a0", 50, 4, 12, 2, 10, false),
        ("fb2 2ms a0", 50, 4, 12, 2, 5, true),
        ("fb2 2ms no-a0", 50, 4, 12, 2, 5, false),
        ("all12 1ms a0", 50, 4, 12, 0, 10, true),
        // The walking set-up, each solve ending at its first rejected line search.
        ("walk stop-on-rejection", 50, 4, 12, 2, 10, true),
    ];
    let mut rows = Vec::new();
    for (name, horizon, iterations, steps, first_batch, substeps, zero_step) in variants {
        if only.is_some_and(|o| o != name) {
            continue;
        }
        let problem = ProblemSettings {
            horizon,
            max_iterations: iterations,
            step_sizes: steps,
            first_batch,
            substeps,
            zero_step,
            stop_on_rejection: name.contains("stop-on-rejection"),
            ..ProblemSettings::default()
        };
        let built = Instant::now();
        let mut mpc = Mpc::gait(&a1, MpcSettings { problem, budget: None, settle_start: true, lead_knots: 0 }, &gait, Some(Arc::clone(&pool))).expect("mpc");
        let build_ms = built.elapsed().as_secs_f64() * 1e3;
        let mut ms = Vec::new();
        let mut cost = Vec::new();
        let (mut searches, mut scored, mut second_batch, mut abandoned) = (0usize, 0usize, 0usize, 0usize);
        // Accepted candidate per line search: index i of α = ½ⁱ, `steps` for α = 0, `steps + 1` for
        // the target, `steps + 2` for none.
        let mut accepted = vec![0usize; steps + 3];
        // After a line search that accepted nothing: how often the next one of the same solve
        // (μ raised) accepts something.
        let (mut after_rejection, mut recovered) = (0usize, 0usize);
        for k in 0..knots {
            let kn = &gait.knots[k];
            let x = planner::gait::knot_state(&a1, kn);
            let t = Instant::now();
            let r = mpc.solve(k as f64 * 0.01, &x, StanceSet::from_mask(u32::from(kn.mask))).expect("solve");
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            cost.push(r.cost);
            let searches_of_solve: Vec<bool> = r.history.iter().filter(|h| h.line_search.scored > 0).map(|h| h.candidate.is_some()).collect();
            for w in searches_of_solve.windows(2).filter(|w| !w[0]) {
                after_rejection += 1;
                recovered += usize::from(w[1]);
            }
            for rec in r.history.iter().filter(|h| h.line_search.scored > 0) {
                searches += 1;
                scored += rec.line_search.scored;
                abandoned += rec.line_search.abandoned;
                // The first batch holds `first_batch` step sizes, α = 0 and the target.
                second_batch += usize::from(first_batch > 0 && rec.line_search.scored > first_batch + 1 + usize::from(zero_step));
                let slot = match rec.candidate {
                    Some(hilqr::rollout::Candidate::Step(a)) if a > 0.0 => ((-a.log2()).round() as usize).min(steps - 1),
                    Some(hilqr::rollout::Candidate::Step(_)) => steps,
                    Some(hilqr::rollout::Candidate::Reference) => steps + 1,
                    None => steps + 2,
                };
                accepted[slot] += 1;
            }
        }
        let per_search = scored as f64 / searches.max(1) as f64;
        let second_share = second_batch as f64 / searches.max(1) as f64;
        let abandoned_share = abandoned as f64 / scored.max(1) as f64;
        let mean = ms.iter().sum::<f64>() / ms.len().max(1) as f64;
        let (p50, c50) = (median(&mut ms.clone()), median(&mut cost));
        println!(
            "{name:18} build {build_ms:7.0} ms  solve p50 {p50:7.1} ms (mean {mean:.1})  cost p50 {c50:8.3}  line searches {searches}: {per_search:.1} scored each, second batch {:.0} %, abandoned {:.0} %",
            100.0 * second_share,
            100.0 * abandoned_share
        );
        println!("{:18} accepted (α = 1, ½, … 1/2^{}, α = 0, target, none): {accepted:?}", "", steps - 1);
        println!("{:18} a line search after one that accepted nothing accepted something in {recovered} of {after_rejection}", "");
        rows.push(format!(
            "{{\"variant\":\"{name}\",\"build_ms\":{build_ms:.1},\"solve_ms_p50\":{p50:.2},\"solve_ms_mean\":{mean:.2},\"cost_p50\":{c50:.4},\"line_searches\":{searches},\"scored_per_search\":{per_search:.2},\"second_batch_share\":{second_share:.3},\"abandoned_share\":{abandoned_share:.3},\"accepted\":{accepted:?},\"after_rejection\":{after_rejection},\"recovered\":{recovered}}}"
        ));
    }
    if json {
        println!("{{\"knots\":{knots},\"variants\":[{}]}}", rows.join(","));
    }
}
