//! The MPC bouncing-ball experiment of Sec. VI-A, with and without the event-driven hybrid
//! cost update, plus the parallel line-search timing.
//!
//! `cargo run --release -p hilqr --example mpc_ball [-- --json] [-- --out DIR]`
//! `--json` prints one JSON object on the last line; `--out DIR` writes Fig. 8-like SVGs.

mod bench;
mod plot;

use clap::Parser;
use hilqr::solver::LineSearchSettings;
use hilqr::systems::ball_mpc::{run_ball_mpc, vi_a_reference, BallMpcConfig, BallMpcRun};
use hilqr::systems::BallMode;
use nalgebra::Vector2;
use serde_json::json;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    /// Write the Fig. 8-like SVGs into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// MPC horizon (knots of 1 ms). Default: ours for VI-A (50).
    #[arg(long)]
    horizon: Option<usize>,
    /// Perturbed initial height [m] (default 4.5; the target starts at 4).
    #[arg(long)]
    z0: Option<f64>,
    /// Perturbed initial velocity [m/s] (default 2; the target starts at rest).
    #[arg(long)]
    v0: Option<f64>,
    /// MPC steps (default 1001).
    #[arg(long)]
    steps: Option<usize>,
    /// Threads of the MPC's line-search pool (0: the calling thread, no pool).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Serial backtracking instead of the parallel line search in the MPC runs.
    #[arg(long)]
    serial: bool,
    /// Print every step of the with-update and without-update runs whose index is in FROM..TO.
    #[arg(long, num_args = 2, value_names = ["FROM", "TO"])]
    trace: Option<Vec<usize>>,
    /// Multiplies the tracking weights Q and Q_N (default 1).
    #[arg(long)]
    q_scale: Option<f64>,
    /// Velocity weight of Q relative to height (default 0.01).
    #[arg(long)]
    q_velocity: Option<f64>,
    /// Do not divide the post-impact Q by e².
    #[arg(long)]
    no_e2_scaling: bool,
    /// Longest timing error an extension bridges [s] (default 0.1).
    #[arg(long)]
    max_extension: Option<f64>,
    /// Skip the line-search timing.
    #[arg(long)]
    no_bench: bool,
    /// Repetitions of the line-search timing (median reported).
    #[arg(long, default_value_t = 21)]
    reps: usize,
}

fn summary(r: &BallMpcRun) -> serde_json::Value {
    json!({
        "unconverged": r.unconverged(),
        "steps": r.solves.len(),
        "rms_tracking_error": r.rms_tracking_error(),
        "rms_height_error": r.rms_height_error(),
        "peak_input_near_impact": r.peak_input_near_impact(0.1),
        "mean_solve_ms": r.mean_solve_ms(),
        "mean_iterations": r.mean_iterations(),
        "statuses": {
            "converged": r.solves.iter().filter(|s| s.status == hilqr::SolveStatus::Converged).count(),
            "line_search_failed": r.solves.iter().filter(|s| s.status == hilqr::SolveStatus::LineSearchFailed).count(),
            "iteration_cap": r.solves.iter().filter(|s| s.status == hilqr::SolveStatus::IterationCap).count(),
            "time_budget": r.solves.iter().filter(|s| s.status == hilqr::SolveStatus::TimeBudget).count(),
            "numerical_failure": r.solves.iter().filter(|s| s.status == hilqr::SolveStatus::NumericalFailure).count(),
        },
        "max_iterations_in_a_step": r.solves.iter().map(|s| s.iterations).max().unwrap_or(0),
        "unconverged_steps": r.solves.iter().enumerate().filter(|(_, s)| s.status != hilqr::SolveStatus::Converged).map(|(i, _)| i).collect::<Vec<_>>(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let reference = vi_a_reference()?;
    let pool = if args.threads == 0 { None } else { Some(Arc::new(rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?)) };
    let configure = |update: bool| {
        let mut c = BallMpcConfig::vi_a(update);
        if let Some(h) = args.horizon {
            c.horizon = h;
        }
        if let Some(q) = args.q_scale {
            c.q_scale = q;
        }
        if let Some(q) = args.q_velocity {
            c.q_velocity = q;
        }
        if args.no_e2_scaling {
            c.post_impact_scaling = false;
        }
        if let Some(m) = args.max_extension {
            c.max_extension = m;
        }
        if let Some(s) = args.steps {
            c.steps = s;
        }
        c.x0 = Vector2::new(args.z0.unwrap_or(c.x0[0]), args.v0.unwrap_or(c.x0[1]));
        c.mode0 = if c.x0[1] >= 0.0 { BallMode::Rising } else { BallMode::Falling };
        if args.serial {
            c.line_search = LineSearchSettings::default();
        }
        c
    };
    let cfg_with = configure(true);
    let with = run_ball_mpc(&cfg_with, &reference, pool.clone())?;
    let without = run_ball_mpc(&configure(false), &reference, pool.clone())?;

    if let Some(tr) = &args.trace {
        for (name, r) in [("with", &with), ("without", &without)] {
            for i in tr[0]..tr[1].min(r.solves.len()) {
                let s = &r.solves[i];
                let xt = r.target.xs[i.min(r.target.horizon())];
                println!("{name} {i}: x = [{:.4}, {:.4}] {:?} target [{:.4}, {:.4}] u = {:.3} {:?} it {} dJ {:.2e} J {:.5}", r.xs[i][0], r.xs[i][1], r.modes[i], xt[0], xt[1], r.us[i], s.status, s.iterations, s.dj, s.cost);
            }
        }
    }
    println!("Sec. VI-A — HiLQR MPC on the bouncing ball (ours beside the paper's)");
    println!(
        "target: 4 m → 2.5 m at rest in 1 s, one bounce (impact at {:.3} s); horizon {} knots ({:.3} s); x₀ = [{}, {}] (target [4, 0]); {} steps; |δJ| < 1e-4",
        with.target_impact,
        cfg_with.horizon,
        cfg_with.horizon as f64 * 1e-3,
        cfg_with.x0[0],
        cfg_with.x0[1],
        cfg_with.steps
    );
    println!("{:<16} {:>12} {:>10} {:>10} {:>12} {:>10} {:>8}", "", "unconverged", "rms err", "rms z", "peak |u| ±0.1s", "solve ms", "iters");
    for (name, r, paper) in [("without update", &without, "8 of 1001"), ("with update", &with, "0 of 1001")] {
        println!(
            "{:<16} {:>12} {:>10.4} {:>10.4} {:>12.2} {:>10.3} {:>8.2}   (paper: {paper} unconverged)",
            name,
            format!("{}/{}", r.unconverged(), r.solves.len()),
            r.rms_tracking_error(),
            r.rms_height_error(),
            r.peak_input_near_impact(0.1),
            r.mean_solve_ms(),
            r.mean_iterations()
        );
    }
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
        plot::fig8(&dir.join("mpc_ball_fig8.svg"), &without, &with)?;
        println!("wrote {}", dir.join("mpc_ball_fig8.svg").display());
    }
    let ls = if args.no_bench { serde_json::Value::Null } else { bench::line_search_timing(args.reps)? };
    if !args.no_bench {
        println!(
        "line search ({}): {} candidates, rollout {:.0} µs each; serial {:.3} ms, parallel (2 threads) {:.3} ms, speedup {:.2}; load average {}",
        ls["system"].as_str().unwrap_or(""),
        ls["candidates"],
        ls["rollout_us"].as_f64().unwrap_or(f64::NAN),
        ls["serial_ms"].as_f64().unwrap_or(f64::NAN),
        ls["parallel_ms"].as_f64().unwrap_or(f64::NAN),
        ls["speedup"].as_f64().unwrap_or(f64::NAN),
        ls["load_average"].as_str().unwrap_or("?"),
        );
    }
    if args.json {
        let out = json!({
            "horizon": cfg_with.horizon,
            "x0": [cfg_with.x0[0], cfg_with.x0[1]],
            "target_impact_s": with.target_impact,
            "with_update": summary(&with),
            "without_update": summary(&without),
            "line_search": ls,
        });
        println!("{out}");
    }
    Ok(())
}
