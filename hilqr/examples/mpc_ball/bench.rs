#![allow(clippy::unit_arg)] // Quadcopter::Data and the engine workspace are ().
//! Parallel line-search timing on a system whose rollouts are long enough to be worth
//! parallelising: the V-D perching quadcopter (N = 750 knots of 2 ms, RK4 with event location;
//! the ball's 200-knot rollouts take a few µs and are not). The same candidate batch — the 12
//! step sizes of the default line search and α = 0 — is rolled out through
//! `BatchRollout::rollout_batch` on the calling thread ("serial") and on a 2-thread rayon pool
//! ("parallel"); medians over `reps` repetitions. A full parallel-line-search solve is also
//! timed both ways and checked to give the same cost bits.

use hilqr::rollout::{BatchRollout, Candidate, EventDrivenRollout, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::solver::LineSearchSettings;
use hilqr::systems::quadcopter::{quadcopter_problem, quadcopter_seed, QUAD_HORIZON};
use hilqr::systems::{QuadMode, Quadcopter};
use hilqr::{HybridSystem, TransitionLinearization};
use serde_json::json;
use std::sync::Arc;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg").map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" ")).unwrap_or_else(|_| "?".into())
}

/// Returns the `line_search` JSON object.
pub fn line_search_timing(reps: usize) -> Result<serde_json::Value, Box<dyn std::error::Error>> {
    let reps = reps.max(5);
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build()?);
    // A realistic iterate: the seed rollout of V-D and the gains of its first backward pass.
    let (mut solver, x0) = quadcopter_problem(TransitionLinearization::Saltation);
    let sys: Quadcopter = solver.system;
    solver.settings.max_iterations = 0;
    solver.solve_from_policy(&x0, QuadMode::Flight, &mut |_, _, m| quadcopter_seed(&sys, m))?;
    solver.compute_gains()?;
    let settings = solver.settings;
    let n = QUAD_HORIZON;
    let ls = LineSearchSettings::default();
    let mut candidates: Vec<Candidate> = (0..ls.max_tries).map(|i| Candidate::Step(ls.alpha_init * ls.alpha_factor.powi(i as i32))).collect();
    candidates.push(Candidate::Step(0.0));
    let shape = RolloutShape { knots: n, substeps: 1, max_events_per_step: settings.integrator.max_events_per_step, forces_per_knot: 0 };
    let engine = EventDrivenRollout;
    let mut slots: Vec<_> = candidates
        .iter()
        .map(|_| RolloutSlot::new(&shape, PolicyScratch::new(sys.create_data(), settings.max_segments, n), BatchRollout::<QuadMode, 7, 6, 2>::create_workspace(&engine, &shape), QuadMode::Flight))
        .collect();
    let spec = RolloutSpec { t0: 0.0, dt: solver.trajectory().dt, substeps: 1, x0, mode0: QuadMode::Flight };
    let mut serial = Vec::with_capacity(reps);
    let mut parallel = Vec::with_capacity(reps);
    for rep in 0..reps {
        for (out, p) in [(&mut serial, None), (&mut parallel, Some(&*pool))] {
            // A new tag per repetition so the extension caches are rebuilt as in a real iteration.
            let batch = PolicyBatch {
                system: &sys,
                integrator: &settings.integrator,
                rule: settings.extension,
                iterate: (solver.trajectory(), solver.gains(), 2 * rep as u64 + u64::from(p.is_some()) + 10),
                reference: None,
                candidates: &candidates,
                budget: None,
            };
            let t = Instant::now();
            engine.rollout_batch(p, &spec, &batch, &mut slots);
            out.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let ok = slots.iter().filter(|s| s.status.is_ok()).count();
    let (serial_ms, parallel_ms) = (median(serial), median(parallel));

    // Whole solves with the parallel line search, on the calling thread vs the 2-thread pool.
    let solve = |p: Option<Arc<rayon::ThreadPool>>| -> Result<(f64, f64, usize), Box<dyn std::error::Error>> {
        let (mut s, x0) = quadcopter_problem(TransitionLinearization::Saltation);
        s.settings.line_search = LineSearchSettings::parallel(12);
        s.set_thread_pool(p);
        let t = Instant::now();
        let r = s.solve_from_policy(&x0, QuadMode::Flight, &mut |_, _, m| quadcopter_seed(&sys, m))?;
        Ok((t.elapsed().as_secs_f64() * 1e3, r.cost, r.iterations))
    };
    let mut solve_serial = Vec::new();
    let mut solve_parallel = Vec::new();
    let mut costs = (0.0, 0.0);
    let mut iterations = 0;
    for _ in 0..5 {
        let a = solve(None)?;
        let b = solve(Some(Arc::clone(&pool)))?;
        solve_serial.push(a.0);
        solve_parallel.push(b.0);
        costs = (a.1, b.1);
        iterations = a.2;
    }
    Ok(json!({
        "system": format!("V-D perching quadcopter, N = {n} knots of 2 ms, event-driven RK4"),
        "candidates": candidates.len(),
        "rollouts_ok": ok,
        "rollout_us": serial_ms * 1e3 / candidates.len() as f64,
        "serial_ms": serial_ms,
        "parallel_ms": parallel_ms,
        "speedup": serial_ms / parallel_ms,
        "threads": 2,
        "reps": reps,
        "solve_iterations": iterations,
        "solve_serial_ms": median(solve_serial),
        "solve_parallel_ms": median(solve_parallel),
        "solve_same_cost_bits": costs.0.to_bits() == costs.1.to_bits(),
        "load_average": load_average(),
    }))
}
