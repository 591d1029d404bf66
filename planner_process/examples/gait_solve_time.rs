//! Solve times of HiLQR MPC on the recorded trot, in-process: warm-started solves every knot
//! from the gait's own states (no plant), for a few settings. A quick way to see what a walking
//! lock-step run will cost before running the stack.
//!
//!   cargo run --release -p planner_process --example gait_solve_time -- [--knots 200] [--json]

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
    let a1 = A1::a1().expect("model");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gait_reference/refs/trot_0p2.json");
    let gait = planner_process::gait::load(&path, 0.01).expect("gait");
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool"));
    // (name, horizon, iterations, step sizes, first batch, substeps, α = 0 rolled out); the
    // first is the walking stack's lock-step set-up (planner_process/config/walk.toml).
    let variants: [(&str, usize, usize, usize, usize, usize, bool); 5] = [
        ("walk (fb2 1ms a0)", 50, 4, 12, 2, 10, true),
        ("fb2 1ms no-a0", 50, 4, 12, 2, 10, false),
        ("fb2 2ms a0", 50, 4, 12, 2, 5, true),
        ("fb2 2ms no-a0", 50, 4, 12, 2, 5, false),
        ("all12 1ms a0", 50, 4, 12, 0, 10, true),
    ];
    let mut rows = Vec::new();
    for (name, horizon, iterations, steps, first_batch, substeps, zero_step) in variants {
        let problem =
            ProblemSettings { horizon, max_iterations: iterations, step_sizes: steps, first_batch, substeps, zero_step, ..ProblemSettings::default() };
        let built = Instant::now();
        let mut mpc = Mpc::gait(&a1, MpcSettings { problem, budget: None, settle_start: true, lead_knots: 0 }, &gait, Some(Arc::clone(&pool))).expect("mpc");
        let build_ms = built.elapsed().as_secs_f64() * 1e3;
        let mut ms = Vec::new();
        let mut cost = Vec::new();
        for k in 0..knots {
            let kn = &gait.knots[k];
            let x = planner::gait::knot_state(&a1, kn);
            let t = Instant::now();
            let r = mpc.solve(k as f64 * 0.01, &x, StanceSet::from_mask(u32::from(kn.mask))).expect("solve");
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            cost.push(r.cost);
        }
        let (p50, c50) = (median(&mut ms.clone()), median(&mut cost));
        println!("{name:18} build {build_ms:7.0} ms  solve p50 {p50:7.1} ms  cost p50 {c50:8.3}");
        rows.push(format!("{{\"variant\":\"{name}\",\"build_ms\":{build_ms:.1},\"solve_ms_p50\":{p50:.2},\"cost_p50\":{c50:.4}}}"));
    }
    if json {
        println!("{{\"knots\":{knots},\"variants\":[{}]}}", rows.join(","));
    }
}
