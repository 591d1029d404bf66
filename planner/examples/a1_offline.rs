//! Offline HiLQR on the A1 (no MPC, no IPC), like Table I: from the stand pose with a lateral
//! base velocity, stand target, 50 knots × 10 ms, solved with Ξ, with D_xR, and with Ξ but no
//! reference extensions. Per solve: status, cost (seed → solution), iterations, accepted step
//! sizes, contact changes in the solution, final state error, solve time; a Hildebrand gait
//! diagram of each solution beside the target as SVG.
//!
//! `cargo run --release -p planner --example a1_offline -- --json [--out-dir DIR] [--velocities 0.3,1.0] [--no-force-terms | --no-contact-terms]`

use clap::Parser;
use dynamics::StanceSet;
use hilqr::{ExtensionRule, HybridSystem, SolveStatus, Trajectory, TransitionLinearization};
use planner::{ProblemSettings, TrackingProblem, A1};
use plotters::prelude::*;
use robot::{NQ, NUM_LEGS, NUM_MOTORS, NX};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    /// Where the gait diagrams go.
    #[arg(long, default_value = "out/a1_offline")]
    out_dir: PathBuf,
    /// Lateral start velocities, m/s.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.3, 1.0])]
    velocities: Vec<f64>,
    /// Iteration cap per solve.
    #[arg(long, default_value_t = 30)]
    max_iterations: usize,
    /// Rollout threads.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Switch the stance-force cost terms (minimum normal force, friction pyramid, internal forces) off.
    #[arg(long)]
    no_force_terms: bool,
    /// Switch only the minimum normal force and the friction pyramid off (keep the internal-force term).
    #[arg(long)]
    no_contact_terms: bool,
}

const LEGS: [&str; NUM_LEGS] = ["FR", "FL", "RR", "RL"];

/// A Hildebrand diagram: one row per leg, black where the foot is in contact.
fn gait_svg(path: &Path, title: &str, rows: &[(&str, &Trajectory<StanceSet, NX, NUM_MOTORS>)]) -> Result<(), Box<dyn std::error::Error>> {
    let n = rows[0].1.horizon();
    let (cell, label, row_h) = (8u32, 60u32, 14u32);
    let height = 30 + rows.len() as u32 * (NUM_LEGS as u32 * row_h + 20);
    let root = SVGBackend::new(path, (label + cell * n as u32 + 10, height)).into_drawing_area();
    root.fill(&WHITE)?;
    root.draw(&Text::new(title.to_string(), (5, 5), ("sans-serif", 14)))?;
    let mut y = 28i32;
    for (name, t) in rows {
        root.draw(&Text::new(name.to_string(), (5, y), ("sans-serif", 12)))?;
        y += 16;
        for (leg, leg_name) in LEGS.iter().enumerate() {
            root.draw(&Text::new(leg_name.to_string(), (20, y), ("sans-serif", 11)))?;
            for k in 0..n {
                let x0 = (label + cell * k as u32) as i32;
                let on = t.modes[k].contains(leg);
                let style = if on { BLACK.filled() } else { RGBColor(235, 235, 235).filled() };
                root.draw(&Rectangle::new([(x0, y), (x0 + cell as i32 - 1, y + row_h as i32 - 3)], style))?;
            }
            y += row_h as i32;
        }
        y += 4;
    }
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    std::fs::create_dir_all(&args.out_dir)?;
    let a1 = A1::a1()?;
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(args.threads).build()?);
    let variants = [
        ("xi", TransitionLinearization::Saltation, ExtensionRule::ByModeWithin { window_ms: 50 }),
        ("dxr", TransitionLinearization::ResetJacobian, ExtensionRule::ByModeWithin { window_ms: 50 }),
        ("no_ext", TransitionLinearization::Saltation, ExtensionRule::None),
    ];
    let mut starts = Vec::new();
    println!("offline HiLQR on the A1: stand target, 50 knots x 10 ms, 1 ms simulator substeps, {} rollout threads, stance-force terms {}", args.threads, if args.no_force_terms { "off" } else if args.no_contact_terms { "internal only" } else { "on" });
    println!("{:>6} {:>7} {:>17} {:>10} {:>10} {:>5} {:>8} {:>10} {:>9}", "v0", "variant", "status", "seed cost", "cost", "iter", "changes", "final err", "time s");
    for &vy in &args.velocities {
        let mut entry = serde_json::Map::new();
        entry.insert("lateral_velocity".into(), vy.into());
        let mut solutions = Vec::new();
        let mut target = None;
        for (name, transition, extension) in variants {
            let mut settings = ProblemSettings { transition, extension, max_iterations: args.max_iterations, ..ProblemSettings::default() };
            if args.no_force_terms || args.no_contact_terms {
                settings.weights.normal_force_weight = 0.0;
                settings.weights.friction_weight = 0.0;
            }
            if args.no_force_terms {
                settings.weights.internal_force_weight = 0.0;
            }
            let mut problem = TrackingProblem::stand(&a1, &settings, Some(Arc::clone(&pool)))?;
            let mut x0 = problem.stand.x;
            x0[NQ + 1] = vy;
            let t = std::time::Instant::now();
            let report = problem.solve(&x0, StanceSet::ALL4)?;
            let secs = t.elapsed().as_secs_f64();
            let traj = problem.solver.trajectory().clone();
            let n = traj.horizon();
            let final_error = a1.difference(&problem.reference.state(n), &traj.xs[n]).norm();
            let accepted: Vec<f64> = report.history.iter().filter_map(|h| h.candidate.map(|_| h.alpha)).collect();
            let reference_wins = report.history.iter().filter(|h| h.candidate == Some(hilqr::rollout::Candidate::Reference)).count();
            let seed_cost = report.history.first().map_or(f64::NAN, |h| h.cost);
            let changes = traj.transition_count();
            println!("{vy:>6.2} {name:>7} {:>17} {seed_cost:>10.3} {:>10.3} {:>5} {changes:>8} {final_error:>10.4} {secs:>9.2}", format!("{:?}", report.status), report.cost, report.iterations);
            entry.insert(
                name.into(),
                serde_json::json!({
                    "status": format!("{:?}", report.status),
                    "converged": report.status == SolveStatus::Converged,
                    "seed_cost": seed_cost,
                    "cost": report.cost,
                    "iterations": report.iterations,
                    "accepted_step_sizes": accepted,
                    "reference_candidate_wins": reference_wins,
                    "contact_changes": changes,
                    "final_state_error": final_error,
                    "final_dj": report.dj,
                    "solve_time_s": secs,
                    "contact_masks": traj.modes.iter().map(|m| m.0).collect::<Vec<_>>(),
                    "final_base_height_m": traj.xs[n][2],
                }),
            );
            if target.is_none() {
                target = Some(problem.reference.trajectory().clone());
            }
            solutions.push((name, traj));
        }
        let target = target.expect("at least one variant");
        let mut rows: Vec<(&str, &Trajectory<StanceSet, NX, NUM_MOTORS>)> = vec![("target", &target)];
        rows.extend(solutions.iter().map(|(n, t)| (*n, t)));
        let svg = args.out_dir.join(format!("gait_v{:.1}.svg", vy).replace('.', "p").replace("psvg", ".svg"));
        gait_svg(&svg, &format!("A1, lateral start velocity {vy} m/s: contact (black) per leg and knot"), &rows)?;
        entry.insert("gait_svg".into(), svg.display().to_string().into());
        starts.push(serde_json::Value::Object(entry));
    }
    if args.json {
        println!("{}", serde_json::json!({ "horizon": 50, "knot_dt_s": 0.01, "substep_ms": 1, "threads": args.threads, "force_terms": if args.no_force_terms { "off" } else if args.no_contact_terms { "internal only" } else { "on" }, "starts": starts }));
    }
    Ok(())
}
