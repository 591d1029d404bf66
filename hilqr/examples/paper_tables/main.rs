//! Reproduces the paper's Sec. V results (Table I and the V-B, V-C, V-D comparisons) and prints
//! ours beside the paper's.
//!
//! `cargo run --release -p hilqr --example paper_tables [-- --json] [-- --out DIR]`
//! `--json` prints one JSON object on the last line; `--out DIR` writes one SVG per system.

mod plot;

use clap::Parser;
use hilqr::systems::bouncing_ball::{table1_problem, table1_seed_force, Table1Method};
use hilqr::systems::curved_surface::curved_surface_problem;
use hilqr::systems::quadcopter::{quad_coordinates, quadcopter_problem, quadcopter_seed, QUAD_HORIZON};
use hilqr::systems::spring_ball::spring_damper_problem;
use hilqr::systems::{BallMode, QuadMode, SpringMode, SurfaceMode};
use hilqr::*;
use plot::{Panel, Series};
use serde_json::json;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
    /// Write one SVG per system into this folder.
    #[arg(long)]
    out: Option<PathBuf>,
}

struct Run<M, const NX: usize, const NU: usize> {
    report: SolveReport<M>,
    traj: Trajectory<M, NX, NU>,
    seed: Trajectory<M, NX, NU>,
    ms: f64,
}

fn timed<M: Clone, const NX: usize, const NU: usize>(f: impl FnOnce() -> (SolveReport<M>, Trajectory<M, NX, NU>, Trajectory<M, NX, NU>)) -> Run<M, NX, NU> {
    let t = std::time::Instant::now();
    let (report, traj, seed) = f();
    let _ = t;
    let ms = report.solve_time.as_secs_f64() * 1e3;
    Run { report, traj, seed, ms }
}

fn bounces<const NU: usize>(t: &Trajectory<BallMode, 2, NU>) -> usize {
    t.all_events().filter(|(_, e)| e.from == BallMode::Falling).count()
}

fn ball(optimal: u8, seed: u8, method: Table1Method, rule: ExtensionRule) -> Run<BallMode, 2, 1> {
    timed(|| {
        let (mut s, x0, u) = table1_problem(optimal, seed, method);
        if method != Table1Method::NoExtension {
            s.settings.extension = rule;
        }
        let mut seed_solver = table1_problem(optimal, seed, method).0;
        seed_solver.settings.max_iterations = 0;
        let _ = seed_solver.solve(&x0, BallMode::Falling, &u);
        let r = s.solve(&x0, BallMode::Falling, &u).expect("valid problem");
        (r, s.trajectory().clone(), seed_solver.trajectory().clone())
    })
}

fn summary<M, const NX: usize, const NU: usize>(r: &Run<M, NX, NU>) -> serde_json::Value {
    json!({
        "cost": r.report.cost,
        "dj": r.report.dj,
        "converged": r.report.status == SolveStatus::Converged,
        "iterations": r.report.iterations,
        "solve_ms": r.ms,
    })
}

fn yn(s: SolveStatus) -> &'static str {
    if s == SolveStatus::Converged { "Yes" } else { "No" }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
    }
    // ---------------- Table I ----------------
    // (optimal, seed, method, paper actual #, paper cost, paper converged)
    let rows: [(u8, u8, Table1Method, u32, f64, bool); 15] = [
        (0, 0, Table1Method::Xi, 0, 53.1, true),
        (0, 0, Table1Method::ResetJacobian, 0, 53.1, true),
        (0, 1, Table1Method::Xi, 1, 114.0, true),
        (0, 1, Table1Method::ResetJacobian, 0, 53.1, true),
        (1, 0, Table1Method::Xi, 0, 97.3, true),
        (1, 0, Table1Method::ResetJacobian, 0, 97.3, true),
        (1, 1, Table1Method::Xi, 1, 42.5, true),
        (1, 1, Table1Method::ResetJacobian, 0, 97.3, true),
        (1, 3, Table1Method::Xi, 1, 42.5, true),
        (1, 3, Table1Method::ResetJacobian, 1, 125.0, false),
        (3, 1, Table1Method::Xi, 1, 105.0, true),
        (3, 1, Table1Method::ResetJacobian, 0, 114.0, true),
        (3, 3, Table1Method::Xi, 3, 0.536, true),
        (3, 3, Table1Method::ResetJacobian, 3, 19.6, false),
        (3, 3, Table1Method::NoExtension, 3, 53.3, false),
    ];
    println!("Table I — bouncing ball (extension rule: by segment; R = 0.5·Δ per knot; e = 0.75)");
    println!("{:>4} {:>4} {:>6} {:>10} | {:>4} {:>9} {:>4} {:>5} {:>8} | paper: {:>4} {:>7} {:>4}", "opt", "seed", "method", "seed u [N]", "#", "cost", "conv", "iters", "ms", "#", "cost", "conv");
    let mut table1 = Vec::new();
    let mut fig4 = Vec::new();
    for &(opt, seed, method, p_b, p_cost, p_conv) in &rows {
        let run = ball(opt, seed, method, ExtensionRule::BySegment);
        let b = bounces(&run.traj);
        println!(
            "{:>4} {:>4} {:>6} {:>10.1} | {:>4} {:>9.4} {:>4} {:>5} {:>8.3} | paper: {:>4} {:>7} {:>4}",
            opt, seed, method.key(), table1_seed_force(opt, seed), b, run.report.cost, yn(run.report.status), run.report.iterations, run.ms, p_b, p_cost,
            if p_conv { "Yes" } else { "No" }
        );
        table1.push(json!({
            "optimal": opt, "seed": seed, "method": method.key(), "bounces": b, "cost": run.report.cost,
            "converged": run.report.status == SolveStatus::Converged, "iterations": run.report.iterations, "solve_ms": run.ms,
        }));
        if opt == 1 && seed == 3 {
            fig4.push((method, run));
        }
    }
    println!("  note: the 1-3 rows depend on the extension rule; with the other rules:");
    for rule in [ExtensionRule::ByMode, ExtensionRule::BySegment] {
        for method in [Table1Method::Xi, Table1Method::ResetJacobian] {
            let r = ball(1, 3, method, rule);
            println!("    1-3 {:>5} {:?}: bounces {} cost {:.4} {:?} ({} it)", method.key(), rule, bounces(&r.traj), r.report.cost, r.report.status, r.report.iterations);
        }
    }
    let r = ball(3, 3, Table1Method::Xi, ExtensionRule::ByMode);
    println!("    3-3    xi ByMode: bounces {} cost {:.4} {:?} ({} it)", bounces(&r.traj), r.report.cost, r.report.status, r.report.iterations);
    if let Some(dir) = &args.out {
        let seed = &fig4[0].1.seed;
        let mut p_traj = vec![Series { label: "seed (3 bounces)".into(), points: (0..=seed.horizon()).map(|k| (seed.time(k), seed.xs[k][0])).collect() }];
        let mut p_u = vec![];
        let mut p_m = vec![];
        for (m, run) in fig4.iter().filter(|(m, _)| *m != Table1Method::NoExtension) {
            let t = &run.traj;
            p_traj.push(Series { label: format!("{} (J = {:.1})", m.key(), run.report.cost), points: (0..=t.horizon()).map(|k| (t.time(k), t.xs[k][0])).collect() });
            p_u.push(Series { label: m.key().into(), points: (0..t.horizon()).map(|k| (t.time(k), t.us[k][0])).collect() });
            p_m.push(Series { label: m.key().into(), points: (0..=t.horizon()).map(|k| (t.time(k), if t.modes[k] == BallMode::Falling { 1.0 } else { 2.0 })).collect() });
        }
        plot::write_svg(&dir.join("bouncing_ball.svg"), "Bouncing ball, 1 bounce optimal, 3 seeded (Fig. 4)", &[
            Panel { title: "height z [m]".into(), x_label: "t [s]", y_label: "z", series: p_traj },
            Panel { title: "input u [N]".into(), x_label: "t [s]", y_label: "u", series: p_u },
            Panel { title: "mode (1 falling, 2 rising)".into(), x_label: "t [s]", y_label: "mode", series: p_m },
        ])?;
    }

    // ---------------- V-B spring-damper ----------------
    let sd = |tr| {
        timed(|| {
            let (mut s, x0, u) = spring_damper_problem(tr);
            let r = s.solve(&x0, SpringMode::Aerial, &u).unwrap();
            let (mut s0, _, _) = spring_damper_problem(tr);
            s0.settings.max_iterations = 0;
            let _ = s0.solve(&x0, SpringMode::Aerial, &u);
            (r, s.trajectory().clone(), s0.trajectory().clone())
        })
    };
    let (sd_xi, sd_dxr) = (sd(TransitionLinearization::Saltation), sd(TransitionLinearization::ResetJacobian));
    println!("\nV-B spring-damper ball (cutoff |δJ| ≤ 1e-4)");
    println!("  xi : J = {:.4}  δJ = {:.2e}  {:?} ({} it, {:.2} ms)   paper: J = 13.21, δJ = 1.7e-4", sd_xi.report.cost, sd_xi.report.dj, sd_xi.report.status, sd_xi.report.iterations, sd_xi.ms);
    println!("  dxr: J = {:.4}  δJ = {:.2e}  {:?} ({} it, {:.2} ms)   paper: J = 13.29, δJ = 1e-3", sd_dxr.report.cost, sd_dxr.report.dj, sd_dxr.report.status, sd_dxr.report.iterations, sd_dxr.ms);
    if let Some(dir) = &args.out {
        let mode_ix = |m: SpringMode| match m { SpringMode::Aerial => 1.0, SpringMode::Compression => 2.0, SpringMode::Release => 3.0 };
        let mut panels = vec![
            Panel { title: "height z [m]".into(), x_label: "t [s]", y_label: "z", series: vec![] },
            Panel { title: "input u [N]".into(), x_label: "t [s]", y_label: "u", series: vec![] },
            Panel { title: "mode (1 air, 2 spring-damper, 3 spring)".into(), x_label: "t [s]", y_label: "mode", series: vec![] },
        ];
        for (name, run) in [("xi", &sd_xi), ("dxr", &sd_dxr)] {
            let t = &run.traj;
            panels[0].series.push(Series { label: format!("{name} (J = {:.2})", run.report.cost), points: (0..=t.horizon()).map(|k| (t.time(k), t.xs[k][0])).collect() });
            panels[1].series.push(Series { label: name.into(), points: (0..t.horizon()).map(|k| (t.time(k), t.us[k][0])).collect() });
            panels[2].series.push(Series { label: name.into(), points: (0..=t.horizon()).map(|k| (t.time(k), mode_ix(t.modes[k]))).collect() });
        }
        plot::write_svg(&dir.join("spring_damper.svg"), "Ball on a spring-damper ground (Fig. 5)", &panels)?;
    }

    // ---------------- V-C curved surface ----------------
    let cs = |tr| {
        timed(|| {
            let (mut s, x0, u) = curved_surface_problem(tr);
            let r = s.solve(&x0, SurfaceMode::Free, &u).unwrap();
            let (mut s0, _, _) = curved_surface_problem(tr);
            s0.settings.max_iterations = 0;
            let _ = s0.solve(&x0, SurfaceMode::Free, &u);
            (r, s.trajectory().clone(), s0.trajectory().clone())
        })
    };
    let (cs_xi, cs_dxr) = (cs(TransitionLinearization::Saltation), cs(TransitionLinearization::ResetJacobian));
    println!("\nV-C ball on a curved surface (cutoff |δJ| ≤ 1e-3; x0 = [1, 0, 1, -1])");
    for (name, run, paper) in [("xi ", &cs_xi, "J = 10.7, lift-off removed"), ("dxr", &cs_dxr, "J = 50.5, ends unconstrained")] {
        println!(
            "  {name}: J = {:.4}  δJ = {:.2e}  {:?} ({} it, {:.2} ms)  modes {:?}   paper: {paper}",
            run.report.cost, run.report.dj, run.report.status, run.report.iterations, run.ms, run.traj.mode_sequence()
        );
    }
    println!("  seed modes {:?}", cs_xi.seed.mode_sequence());
    if let Some(dir) = &args.out {
        let mut panels = vec![
            Panel { title: "path (y, z) [m] on the circle r = 2".into(), x_label: "y", y_label: "z", series: vec![] },
            Panel { title: "input |u| [N]".into(), x_label: "t [s]", y_label: "|u|", series: vec![] },
            Panel { title: "mode (1 free, 2 sliding)".into(), x_label: "t [s]", y_label: "mode", series: vec![] },
        ];
        panels[0].series.push(Series { label: "seed".into(), points: cs_xi.seed.xs.iter().map(|x| (x[0], x[1])).collect() });
        for (name, run) in [("xi", &cs_xi), ("dxr", &cs_dxr)] {
            let t = &run.traj;
            panels[0].series.push(Series { label: format!("{name} (J = {:.1})", run.report.cost), points: t.xs.iter().map(|x| (x[0], x[1])).collect() });
            panels[1].series.push(Series { label: name.into(), points: (0..t.horizon()).map(|k| (t.time(k), t.us[k].norm())).collect() });
            panels[2].series.push(Series { label: name.into(), points: (0..=t.horizon()).map(|k| (t.time(k), if t.modes[k] == SurfaceMode::Free { 1.0 } else { 2.0 })).collect() });
        }
        panels[0].series.push(Series { label: "surface".into(), points: (0..=200).map(|i| { let a = std::f64::consts::PI * (1.0 + i as f64 / 200.0); (2.0 * a.cos(), 2.0 * a.sin()) }).collect() });
        plot::write_svg(&dir.join("curved_surface.svg"), "Ball on a curved surface, plastic impacts (Fig. 6)", &panels)?;
    }

    // ---------------- V-D quadcopter ----------------
    let qd = |tr| {
        timed(|| {
            let (mut s, x0) = quadcopter_problem(tr);
            let sys = s.system;
            let r = s.solve_from_policy(&x0, QuadMode::Flight, &mut |_, _, m| quadcopter_seed(&sys, m)).unwrap();
            let (mut s0, _) = quadcopter_problem(tr);
            s0.settings.max_iterations = 0;
            let _ = s0.solve_from_policy(&x0, QuadMode::Flight, &mut |_, _, m| quadcopter_seed(&sys, m));
            (r, s.trajectory().clone(), s0.trajectory().clone())
        })
    };
    let (q_xi, q_dxr) = (qd(TransitionLinearization::Saltation), qd(TransitionLinearization::ResetJacobian));
    println!("\nV-D perching quadcopter (cutoff |δJ| ≤ 0.5; μ = 0.3; N = {QUAD_HORIZON}, Δ = 2 ms)");
    for (name, run, paper) in [("xi ", &q_xi, "J = 4.76, δJ = 0.17, converged"), ("dxr", &q_dxr, "J = 2.66e3, δJ = 3e5, not converged")] {
        let xn = quad_coordinates(&run.traj.xs[run.traj.horizon()]);
        println!(
            "  {name}: J = {:.4}  δJ = {:.2e}  {:?} ({} it, {:.2} ms)  modes {:?}  x_N = [{:.3}, {:.3}, {:.3}, {:.2}, {:.2}, {:.2}]   paper: {paper}",
            run.report.cost, run.report.dj, run.report.status, run.report.iterations, run.ms, run.traj.mode_sequence(), xn[0], xn[1], xn[2], xn[3], xn[4], xn[5]
        );
    }
    println!("  seed modes {:?}", q_xi.seed.mode_sequence());
    if let Some(dir) = &args.out {
        let mode_ix = |m: QuadMode| match m { QuadMode::Flight => 1.0, QuadMode::LeftContact => 2.0, QuadMode::RightContact => 3.0, QuadMode::Latched => 4.0 };
        let mut panels = vec![
            Panel { title: "path (y, z) [m] and the circle r = 5".into(), x_label: "y", y_label: "z", series: vec![] },
            Panel { title: "total thrust u1 + u2 [N]".into(), x_label: "t [s]", y_label: "u", series: vec![] },
            Panel { title: "mode (1 flight, 2 left, 3 right, 4 latched)".into(), x_label: "t [s]", y_label: "mode", series: vec![] },
        ];
        panels[0].series.push(Series { label: "seed".into(), points: q_xi.seed.xs.iter().map(|x| (x[0], x[1])).collect() });
        for (name, run) in [("xi", &q_xi), ("dxr", &q_dxr)] {
            let t = &run.traj;
            panels[0].series.push(Series { label: format!("{name} (J = {:.1})", run.report.cost), points: t.xs.iter().map(|x| (x[0], x[1])).collect() });
            panels[1].series.push(Series { label: name.into(), points: (0..t.horizon()).map(|k| (t.time(k), t.us[k][0] + t.us[k][1])).collect() });
            panels[2].series.push(Series { label: name.into(), points: (0..=t.horizon()).map(|k| (t.time(k), mode_ix(t.modes[k]))).collect() });
        }
        panels[0].series.push(Series { label: "surface".into(), points: (0..=200).map(|i| { let a = -0.6 + 1.8 * i as f64 / 200.0; (5.0 * a.cos(), 5.0 * a.sin()) }).collect() });
        plot::write_svg(&dir.join("quadcopter.svg"), "Perching quadcopter (Fig. 7)", &panels)?;
    }

    if args.json {
        let out = json!({
            "table1": table1,
            "spring_damper": { "xi": summary(&sd_xi), "dxr": summary(&sd_dxr) },
            "curved_surface": { "xi": summary(&cs_xi), "dxr": summary(&cs_dxr) },
            "quadcopter": { "xi": summary(&q_xi), "dxr": summary(&q_dxr) },
        });
        println!("{}", serde_json::to_string(&out)?);
    }
    Ok(())
}
