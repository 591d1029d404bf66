//! Speed of the simulator: one step with four feet in contact, the real-time factor on one
//! thread, and a batch of 64 rollouts × 500 steps on a rayon pool of 1 and 2 threads.
//!
//! `cargo run --release -p sim --example sim_bench -- [--json] [--runs R] [--steps N]`
//!
//! Each figure is the median over R runs (default 7). The machine is shared: the 1-minute load
//! average is printed beside the figures (before and after); batch speedup near 2 needs two idle
//! cores. With `--json` the last line is one JSON object.

use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use sim::{BatchRollout, MotorCommand, PolicyInput, RolloutSpec, SimParams, Simulator};

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    /// Runs per figure (the median is reported).
    #[arg(long, default_value_t = 7)]
    runs: usize,
    /// Steps per run of the single-step timing.
    #[arg(long, default_value_t = 20_000)]
    steps: usize,
}

fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| s.split_whitespace().next()?.parse().ok()).unwrap_or(f64::NAN)
}

fn median(mut x: Vec<f64>) -> f64 {
    robot::stats::median(&mut x).unwrap_or(f64::NAN)
}

fn main() {
    let args = Args::parse();
    let runs = args.runs.max(5);
    let load_before = load_average();
    let params = SimParams::default();
    let model = Arc::new(dynamics::Model::a1().expect("A1 model"));
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);

    // Single step, standing on four feet (settled first, so every step has 4 contacts).
    let mut sim = Simulator::new(model.clone(), params).expect("simulator");
    let mut state = sim.stand_state(&robot::STAND_POSE, 0.0).expect("stand");
    for _ in 0..2000 {
        sim.step(&mut state, &hold).expect("step");
    }
    assert_eq!(state.contact_mask, 0b1111);
    let start = state.clone();
    let mut step_runs = Vec::new();
    for _ in 0..runs {
        state.copy_from(&start);
        let t = Instant::now();
        for _ in 0..args.steps {
            std::hint::black_box(sim.step(&mut state, std::hint::black_box(&hold)).expect("step"));
        }
        step_runs.push(t.elapsed().as_secs_f64() * 1e6 / args.steps as f64);
    }
    // The fastest run: on a shared machine the figure least disturbed by neighbours, the one to
    // compare two builds by (interleaved).
    let step_us_min = step_runs.iter().copied().fold(f64::INFINITY, f64::min);
    let step_us = median(step_runs);
    let realtime_factor = params.dt * 1e6 / step_us;

    // Batch: 64 rollouts of 50 knots × 10 substeps (500 steps of 1 ms), one policy per rollout.
    let spec = RolloutSpec { knots: 50, knot_dt: 0.01, substeps: 10 };
    let mut batch = BatchRollout::new(model, &params, spec, 64, 64).expect("batch");
    let policy = |i: &PolicyInput<'_>, c: &mut MotorCommand| {
        *c = hold;
        let alpha = i.rollout as f64 / 64.0;
        for (m, motor) in c.motors.iter_mut().enumerate() {
            motor.tau = alpha * 2.0 * ((i.knot as f64) * 0.2 + m as f64).sin();
        }
    };
    let time_batch = |batch: &mut BatchRollout, threads: usize| -> f64 {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        batch.run(&pool, &start, 64, &policy).expect("warm-up");
        median(
            (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    batch.run(&pool, &start, 64, &policy).expect("batch");
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect(),
        )
    };
    let batch_1 = time_batch(&mut batch, 1);
    let batch_2 = time_batch(&mut batch, 2);
    let speedup = batch_1 / batch_2;
    // What two threads give right now on this shared machine, for any CPU-bound work: 64
    // independent arithmetic tasks of about the same length as a rollout.
    let calibration = |threads: usize| -> f64 {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        median(
            (0..runs)
                .map(|_| {
                    let t = Instant::now();
                    let s: f64 = pool.install(|| {
                        use rayon::prelude::*;
                        (0..64u64)
                            .into_par_iter()
                            .map(|i| (0..400_000u64).fold(i as f64, |a, k| (a + k as f64).sqrt() * 1.000001))
                            .sum()
                    });
                    std::hint::black_box(s);
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let machine_speedup = calibration(1) / calibration(2);
    let load_after = load_average();

    println!("sim_bench (A1, dt {} ms, medians of {runs} runs; load average {load_before:.2} before, {load_after:.2} after)", params.dt * 1e3);
    println!("  step, 4 feet in contact      {step_us:8.2} µs   → real-time factor {realtime_factor:.0} on one thread (fastest run {step_us_min:.2} µs)");
    println!("  batch 64 × 500 steps, 1 thr  {batch_1:8.1} ms");
    println!("  batch 64 × 500 steps, 2 thr  {batch_2:8.1} ms   → speedup {speedup:.2}");
    println!("  (plain arithmetic tasks on the same pools: speedup {machine_speedup:.2} — what the shared machine allows now)");
    if args.json {
        let out = serde_json::json!({
            "step_us": step_us,
            "step_us_min": step_us_min,
            "realtime_factor_1thread": realtime_factor,
            "batch_64x500_ms": batch_2,
            "batch_64x500_ms_1thread": batch_1,
            "batch_speedup": speedup,
            "batch_threads": 2,
            "machine_parallel_speedup": machine_speedup,
            "runs": runs,
            "load_average_before": load_before,
            "load_average_after": load_after,
        });
        println!("{out}");
    }
}
