//! One HiLQR iteration on the A1 at 50 knots, split into linearisation, saltation, Riccati,
//! rollouts and scoring, in two settings, and the per-iteration wall time of real solves.
//!
//! - `paper`: 1 ms substeps, one parallel batch of 12 step sizes + α = 0 + the reference (IV-B);
//! - `fast`: 2 ms substeps (one-knot prediction as good as at 1 ms, and a 0.5 s closed loop
//!   from 0.3 m/s within 0.8 % of the 1 ms plant; 5 ms drifts 3 %, and after a 1 m/s start both
//!   diverge — `examples/step_choice.rs`), a first batch of 4 step sizes + the reference and the other 8
//!   only when it rejects, no α = 0, linearisation parallel over knots, and the one-projection
//!   step (`StepModel::ProjectedEuler`).
//!
//! The iterate timed is the one a 1 m/s lateral start reaches after 4 iterations (it has
//! contact events, so saltation matrices are part of it). Components are medians of repeated
//! calls on the same data; iteration times are medians over the iterations of real solves
//! (the difference of consecutive `wall_time`s), with the line search's early stop (the default)
//! and without it, alternated. Timing figures vary with the load of this
//! 2-core machine; quote medians and the same run's ratios.
//!
//! `cargo run --release -p planner --example a1_bench -- --json`

use clap::Parser;
use dynamics::StanceSet;
use hilqr::cost::Cost;
use hilqr::rollout::{BatchRollout, Candidate, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::saltation::transition_jacobian;
use hilqr::solver::backward::backward_pass;
use hilqr::solver::forward::trajectory_cost;
use hilqr::solver::linearize::{linearize_step, PreEventMap};
use hilqr::system::{InputMatrix, TangentMatrix};
use hilqr::{HybridSystem, SolverSettings};
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::{NDX, NQ, NUM_MOTORS};
use std::sync::Arc;
use std::time::Instant;

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    /// Rollout threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Repetitions per component.
    #[arg(long, default_value_t = 15)]
    reps: usize,
    /// Rounds of real solves, alternating with and without early stop.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn time_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    median((0..reps).map(|_| {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e3
    }).collect())
}

fn paper() -> ProblemSettings {
    ProblemSettings { max_iterations: 4, ..ProblemSettings::default() }
}

fn fast() -> ProblemSettings {
    ProblemSettings { substeps: 5, max_iterations: 4, step_sizes: 12, ..ProblemSettings::default() }
}

fn fast_solver_settings(s: &mut SolverSettings) {
    s.line_search.first_batch = 4;
    s.line_search.include_zero_step = false;
}

/// Component medians (ms) for one setting.
fn components(a1: &A1, settings: &ProblemSettings, is_fast: bool, pool: &Arc<rayon::ThreadPool>, reps: usize) -> serde_json::Value {
    let mut p = TrackingProblem::stand(a1, settings, Some(Arc::clone(pool))).expect("problem");
    if is_fast {
        fast_solver_settings(&mut p.solver.settings);
    }
    let mut x0 = p.stand.x;
    x0[NQ + 1] = 1.0;
    p.solve(&x0, StanceSet::ALL4).expect("solve");
    let st = p.solver.settings;
    let rc = p.solver.reference_candidate_mut().clone();
    let traj = p.solver.trajectory().clone();
    let n = traj.horizon();
    let events = traj.transition_count();
    let mut data = a1.create_data();
    let (mut a, mut b) = (vec![TangentMatrix::<NDX>::zeros(); n], vec![InputMatrix::<NDX, NUM_MOTORS>::zeros(); n]);
    let mut pre: Vec<Vec<PreEventMap<NDX, NUM_MOTORS>>> = (0..n).map(|_| Vec::with_capacity(16)).collect();
    let linearize_all = time_ms(reps, || {
        for k in 0..n {
            linearize_step(a1, &mut data, &st.integrator, st.transition, st.step_linearization, traj.modes[k], traj.time(k), traj.dt, &traj.xs[k], &traj.us[k], &traj.events[k], &mut a[k], &mut b[k], None);
        }
    });
    let saltation = time_ms(reps, || {
        for (k, e) in traj.all_events() {
            std::hint::black_box(transition_jacobian(st.transition, a1, &mut data, e.from, e.to, e.t, &e.x_minus, &traj.us[k]));
        }
    });
    // Linearisation parallel over knots (what the solver does with a pool), for comparison.
    let mut datas: Vec<_> = (0..pool.current_num_threads()).map(|_| a1.create_data()).collect();
    let chunk = n.div_ceil(datas.len());
    let linearize_parallel = time_ms(reps, || {
        use rayon::prelude::*;
        pool.install(|| {
            a.par_chunks_mut(chunk).zip(b.par_chunks_mut(chunk)).zip(datas.par_iter_mut()).enumerate().for_each(|(c, ((ac, bc), d))| {
                for j in 0..ac.len() {
                    let k = c * chunk + j;
                    linearize_step(a1, d, &st.integrator, st.transition, st.step_linearization, traj.modes[k], traj.time(k), traj.dt, &traj.xs[k], &traj.us[k], &traj.events[k], &mut ac[j], &mut bc[j], None);
                }
            });
        });
    });
    let mut gains = p.solver.gains().clone();
    let cost = &p.solver.cost;
    let riccati = time_ms(reps, || {
        backward_pass(cost, &traj, &a, &b, &pre, 0.0, &mut gains).expect("positive definite");
    });
    pre.clear();
    // The line search's rollouts.
    let engine = p.solver.rollout_engine();
    let ls = st.line_search;
    let mut candidates: Vec<Candidate> = (0..if is_fast { ls.first_batch } else { ls.max_tries }).map(|i| Candidate::Step(0.5f64.powi(i as i32))).collect();
    if ls.include_zero_step {
        candidates.push(Candidate::Step(0.0));
    }
    candidates.push(Candidate::Reference);
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: st.integrator.max_events_per_step, forces_per_knot: engine.forces_per_knot() };
    let mut slots: Vec<_> = candidates.iter().map(|_| RolloutSlot::new(&shape, PolicyScratch::new(a1.create_data(), st.max_segments, n), engine.create_workspace(&shape), StanceSet::ALL4)).collect();
    let spec = RolloutSpec { t0: 0.0, dt: traj.dt, substeps: st.substeps, x0, mode0: StanceSet::ALL4 };
    let mut tag = 10u64;
    let rollouts = time_ms(reps, || {
        tag += 2;
        let batch = PolicyBatch { system: a1, integrator: &st.integrator, rule: st.extension, iterate: (&traj, &gains, tag), reference: Some((&rc.traj, &rc.gains, tag + 1)), candidates: &candidates, budget: None };
        engine.rollout_batch(Some(pool), &spec, &batch, &mut slots);
    });
    let scoring = time_ms(reps, || {
        for s in slots.iter_mut() {
            std::hint::black_box(trajectory_cost(cost, &mut s.buffer.traj));
        }
    });
    let _ = cost.has_transition_cost();
    serde_json::json!({
        "substeps": st.substeps,
        "candidates": candidates.len(),
        "events_in_iterate": events,
        "linearize_ms": linearize_all - saltation,
        "linearize_parallel_ms": linearize_parallel,
        "saltation_ms": saltation,
        "riccati_ms": riccati,
        "rollouts_ms": rollouts,
        "scoring_ms": scoring,
        "sum_ms": if is_fast { linearize_parallel + riccati + rollouts + scoring } else { linearize_all + riccati + rollouts + scoring },
    })
}

/// Wall times (ms) of the iterations of real solves from several lateral starts, with the line
/// search's early stop on or off, and the rollouts (abandoned, scored).
fn iteration_times(a1: &A1, settings: &ProblemSettings, is_fast: bool, pool: &Arc<rayon::ThreadPool>, early_stop: bool) -> (Vec<f64>, usize, usize) {
    let (mut times, mut abandoned, mut scored) = (Vec::new(), 0, 0);
    for vy in [0.3, 0.6, 1.0] {
        let s = ProblemSettings { max_iterations: 8, ..*settings };
        let mut p = TrackingProblem::stand(a1, &s, Some(Arc::clone(pool))).expect("problem");
        if is_fast {
            fast_solver_settings(&mut p.solver.settings);
        }
        p.solver.settings.line_search.early_stop = early_stop;
        let mut x0 = p.stand.x;
        x0[NQ + 1] = vy;
        let r = p.solve(&x0, StanceSet::ALL4).expect("solve");
        for w in r.history.windows(2) {
            times.push((w[1].wall_time - w[0].wall_time).as_secs_f64() * 1e3);
        }
        abandoned += r.history.iter().map(|h| h.line_search.abandoned).sum::<usize>();
        scored += r.history.iter().map(|h| h.line_search.scored).sum::<usize>();
    }
    (times, abandoned, scored)
}

/// Per-iteration medians with and without early stop, runs alternated `rounds` times so that a
/// change of load hits both alike: (with, without, iterations per run, abandoned share).
fn iteration_ms(a1: &A1, settings: &ProblemSettings, is_fast: bool, pool: &Arc<rayon::ThreadPool>, rounds: usize) -> (f64, f64, usize, f64) {
    let (mut with, mut without, mut n, mut abandoned, mut scored) = (Vec::new(), Vec::new(), 0, 0, 0);
    for _ in 0..rounds {
        let (t, a, s) = iteration_times(a1, settings, is_fast, pool, true);
        n = t.len();
        with.extend(t);
        abandoned += a;
        scored += s;
        without.extend(iteration_times(a1, settings, is_fast, pool, false).0);
    }
    (median(with), median(without), n, abandoned as f64 / scored.max(1) as f64)
}

fn main() {
    let args = Args::parse();
    let a1 = A1::a1().expect("model");
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().expect("pool"));
    // The fast setting linearises the one-projection step (ProjectedEuler): one impact-map
    // derivative per knot instead of two, for 0.5-1.4 % one-knot error instead of 0.3-0.9 %.
    let mut a1_fast = a1.clone();
    a1_fast.settings.step = planner::StepModel::ProjectedEuler;
    let paper_c = components(&a1, &paper(), false, &pool, args.reps);
    let fast_c = components(&a1_fast, &fast(), true, &pool, args.reps);
    let (paper_it, paper_full, n_paper, paper_abandoned) = iteration_ms(&a1, &paper(), false, &pool, args.rounds);
    let (fast_it, fast_full, n_fast, fast_abandoned) = iteration_ms(&a1_fast, &fast(), true, &pool, args.rounds);
    println!("one HiLQR iteration on the A1, 50 knots, {} threads (medians, ms)", args.threads);
    for (name, c) in [("paper", &paper_c), ("fast", &fast_c)] {
        println!(
            "{name:>6}: linearize {:.2} (parallel {:.2}) + saltation {:.2} ({} events), riccati {:.2}, rollouts {:.2} ({} candidates, {} substeps), scoring {:.2}",
            c["linearize_ms"].as_f64().unwrap(), c["linearize_parallel_ms"].as_f64().unwrap(), c["saltation_ms"].as_f64().unwrap(), c["events_in_iterate"],
            c["riccati_ms"].as_f64().unwrap(), c["rollouts_ms"].as_f64().unwrap(), c["candidates"], c["substeps"], c["scoring_ms"].as_f64().unwrap()
        );
    }
    println!("per iteration of real solves: paper {paper_it:.2} ms ({n_paper} iterations), fast {fast_it:.2} ms ({n_fast} iterations)");
    println!(
        "  without early stop: paper {paper_full:.2} ms, fast {fast_full:.2} ms (rollouts abandoned with it: paper {:.0} %, fast {:.0} %)",
        100.0 * paper_abandoned,
        100.0 * fast_abandoned
    );
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "threads": args.threads,
                "paper_ms_per_iteration": paper_it,
                "fast_ms_per_iteration": fast_it,
                "paper_ms_per_iteration_without_early_stop": paper_full,
                "fast_ms_per_iteration_without_early_stop": fast_full,
                "paper_abandoned_share": paper_abandoned,
                "fast_abandoned_share": fast_abandoned,
                "rounds": args.rounds,
                "linearize_ms": paper_c["linearize_ms"],
                "saltation_ms": paper_c["saltation_ms"],
                "riccati_ms": paper_c["riccati_ms"],
                "rollouts_ms": paper_c["rollouts_ms"],
                "scoring_ms": paper_c["scoring_ms"],
                "paper": paper_c,
                "fast": fast_c,
            })
        );
    }
}
