//! Replays a lock-step run's planner offline: the recorded estimates (a `launch` run's
//! `run.mcap`) are fed to the same MPC the planner process builds from the same settings file,
//! solve by solve, so each solve can be looked into — its iterations, step sizes, contact
//! sequence and what its cost pays for — and a setting changed to see what it would have
//! planned from the same states (open loop: the robot does not respond to the replayed plans).
//!
//!   cargo run --release -p planner_process --example replay_solves -- RUN.mcap \
//!       --config planner_process/config/walk.toml \
//!       [--gait-reference gait_reference/refs/trot_0p2.json] [--until 1.0] [--detail 0.61,0.62] [--json]
//!
//! `--set key=value` overrides one top-level setting of the file (e.g. `lock-step-iterations=20`).
//! A solve's line: robot time, status, iterations, cost, transitions of the plan and the
//! recorded planner's cost for the same state when the recording has it. `--detail` times add
//! the iteration history with each line search's candidates (cost against step size, the
//! paper's Fig. 2; in `--json` under the solve's `history`; `--fig2 FILE.svg` draws the first
//! detailed solve's first line search) and the final plan's cost by term and by knot.

use dynamics::StanceSet;
use hilqr::rollout::Candidate;
use msgs::{EstimatedState, Trajectory};
use planner::{Mpc, A1};
use planner_process::{Clock, PlannerConfig};
use record::{read_recording, TopicKind};
use std::collections::HashMap;
use std::path::PathBuf;

struct Args {
    recording: PathBuf,
    config: Option<PathBuf>,
    gait: Option<PathBuf>,
    until: f64,
    detail: Vec<f64>,
    set: Vec<String>,
    json: bool,
    reproduce: bool,
    fig2: Option<PathBuf>,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args {
        recording: PathBuf::new(),
        config: None,
        gait: None,
        until: f64::INFINITY,
        detail: Vec::new(),
        set: Vec::new(),
        json: false,
        reproduce: false,
        fig2: None,
    };
    let value = |name: &str, it: &mut dyn Iterator<Item = String>| it.next().ok_or(format!("{name} needs a value"));
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--config" => a.config = Some(value("--config", &mut it)?.into()),
            "--gait-reference" => a.gait = Some(value("--gait-reference", &mut it)?.into()),
            "--until" => a.until = value("--until", &mut it)?.parse().map_err(|e| format!("--until: {e}"))?,
            "--detail" => {
                for t in value("--detail", &mut it)?.split(',') {
                    a.detail.push(t.parse().map_err(|e| format!("--detail: {e}"))?);
                }
            }
            "--set" => a.set.push(value("--set", &mut it)?),
            "--json" => a.json = true,
            "--reproduce" => a.reproduce = true,
            "--fig2" => a.fig2 = Some(value("--fig2", &mut it)?.into()),
            s if s.starts_with("--") => return Err(format!("unknown option {s}")),
            s => a.recording = s.into(),
        }
    }
    if a.recording.as_os_str().is_empty() {
        return Err("usage: replay_solves RUN.mcap [--config FILE] [--gait-reference FILE] [--until T] [--detail T,..] [--set k=v] [--json]".into());
    }
    Ok(a)
}

fn config(a: &Args) -> Result<PlannerConfig, String> {
    let text = match &a.config {
        Some(p) => std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?,
        None => String::new(),
    };
    // Overrides are top-level keys: they go before the file's first table.
    let text = a.set.iter().map(|s| s.replacen('=', " = ", 1) + "\n").collect::<String>() + &text;
    let mut cfg: PlannerConfig = toml::from_str(&text).map_err(|e| format!("settings: {e}"))?;
    if a.gait.is_some() {
        cfg.gait_reference.clone_from(&a.gait);
    }
    Ok(cfg)
}

fn main() {
    let mut args = parse().unwrap_or_else(|e| {
        eprintln!("replay_solves: {e}");
        std::process::exit(2)
    });
    let cfg = config(&args).unwrap_or_else(|e| {
        eprintln!("replay_solves: {e}");
        std::process::exit(2)
    });
    let rec = read_recording(&args.recording).unwrap_or_else(|e| {
        eprintln!("replay_solves: {e}");
        std::process::exit(2)
    });
    let a1 = A1::a1().expect("model");
    let settings = cfg.mpc_settings(Clock::LockStep).expect("settings");
    let pool = planner_process::worker::thread_pool(cfg.threads, &cfg.cores).expect("pool");
    let pool_for_check = pool.clone();
    let mut mpc = match &cfg.gait_reference {
        Some(p) => {
            let gait = planner_process::gait::load(p, settings.problem.dt).unwrap_or_else(|e| {
                eprintln!("replay_solves: {}: {e}", p.display());
                std::process::exit(2)
            });
            Mpc::gait(&a1, settings, &gait, Some(pool)).expect("mpc")
        }
        None => Mpc::new(&a1, settings, Some(pool)).expect("mpc"),
    };
    let recorded: HashMap<u64, f64> =
        rec.decode::<Trajectory>(TopicKind::Trajectory).iter().filter(|t| t.final_plan != 0).map(|t| (t.t0_robot_ns, t.cost)).collect();
    let mut last_t = None;
    let mut rows = Vec::new();
    for est in rec.decode::<EstimatedState>(TopicKind::EstimatedState) {
        let t = est.robot_time_ns as f64 * 1e-9;
        if t > args.until + 1e-9 {
            break;
        }
        if !cfg.on_grid(est.robot_time_ns) || last_t.is_some_and(|l| est.robot_time_ns <= l) {
            continue;
        }
        last_t = Some(est.robot_time_ns);
        let (q, v) = est.to_qv();
        let x = a1.chart().state_to_model(&q, &v);
        let mode = StanceSet(u32::from(est.contact_mask) & 0b1111);
        let report = match mpc.solve(t, &x, mode) {
            Ok(r) => r,
            Err(e) => {
                println!("{t:.3} error {e}");
                mpc.reset();
                continue;
            }
        };
        let traj = mpc.problem.solver.trajectory();
        let transitions: usize = traj.events.iter().map(|e| e.len()).sum();
        let was = recorded.get(&est.robot_time_ns).copied();
        let was_text = was.map_or(String::new(), |c| format!("  recorded {c:.2}"));
        println!("{t:.3} {:?} it {:2} cost {:10.2} transitions {transitions:2}{was_text}", report.status, report.iterations, report.cost);
        rows.push(format!(
            "{{\"t\":{t:.3},\"status\":\"{:?}\",\"iterations\":{},\"cost\":{},\"transitions\":{transitions},\"recorded_cost\":{}}}",
            report.status,
            report.iterations,
            report.cost,
            was.map_or("null".into(), |c| c.to_string())
        ));
        if args.detail.iter().any(|d| (d - t).abs() < 5e-4) {
            detail(&mpc, &report);
            if let Some(path) = args.fig2.take() {
                match fig2(&report, t, &path) {
                    Ok(()) => println!("  wrote {}", path.display()),
                    Err(e) => eprintln!("replay_solves: {}: {e}", path.display()),
                }
            }
            if args.reproduce {
                reproduce(&mut mpc, &pool_for_check);
            }
            let row = rows.pop().expect("this solve's row");
            rows.push(format!("{},\"history\":{}}}", &row[..row.len() - 1], history_json(&report)));
        }
    }
    if args.json {
        println!("{{\"solves\":[{}]}}", rows.join(","));
    }
}

/// Rolls the final iterate out again at α = 0 — with the gains of a fresh backward pass at it
/// (the line search's α = 0 candidate) and with zero gains (its recorded inputs open loop) —
/// and says where each departs from the iterate. A consistent rollout reproduces it exactly;
/// the departure is what no step size of the next line search can improve on. (This changes
/// the MPC's gains: the solves after it are no longer the recorded planner's.)
fn reproduce(mpc: &mut Mpc, pool: &std::sync::Arc<rayon::ThreadPool>) {
    use hilqr::rollout::{BatchRollout, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
    use hilqr::HybridSystem;
    let solver = &mut mpc.problem.solver;
    if let Err(e) = solver.compute_gains() {
        println!("  reproduce: no gains ({e})");
        return;
    }
    let traj = solver.trajectory().clone();
    let fresh = solver.gains().clone();
    let mut zero = fresh.clone();
    zero.K.iter_mut().for_each(|k| k.fill(0.0));
    let st = solver.settings;
    let engine = solver.rollout_engine();
    let sys = &solver.system;
    let n = traj.horizon();
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: 16, forces_per_knot: engine.forces_per_knot() };
    let spec = RolloutSpec { t0: traj.t0, dt: traj.dt, substeps: st.substeps, x0: traj.xs[0], mode0: traj.modes[0] };
    for (name, gains) in [("fresh gains", &fresh), ("zero gains", &zero)] {
        let candidates = [Candidate::Step(0.0)];
        let mut slots = vec![RolloutSlot::new(&shape, PolicyScratch::new(sys.create_data(), 64, n), engine.create_workspace(&shape), traj.modes[0])];
        let batch = PolicyBatch {
            system: sys,
            integrator: &st.integrator,
            rule: st.extension,
            iterate: (&traj, gains, 999_999),
            reference: None,
            candidates: &candidates,
            budget: None,
        };
        engine.rollout_batch(Some(pool), &spec, &batch, &mut slots);
        let cost = hilqr::solver::forward::rollout_cost(&solver.cost, &mut slots[0].buffer);
        let out = &slots[0].buffer.traj;
        let dev: Vec<f64> = (0..=n).map(|k| sys.difference(&traj.xs[k], &out.xs[k]).norm()).collect();
        let first = dev.iter().position(|&d| d > 1e-9);
        println!(
            "  reproduce ({name}): {:?}, cost {cost:.2} (iterate {:.2}), first knot off by > 1e-9: {first:?}, max ‖x ⊖ x_iterate‖ {:.3e}, modes equal at {} of {} knots",
            slots[0].status.as_ref().map(|_| "ok"),
            traj.cost,
            dev.iter().cloned().fold(0.0, f64::max),
            (0..n).filter(|&k| out.modes[k] == traj.modes[k]).count(),
            n
        );
        if let Some(k0) = first {
            let ks: Vec<String> = (k0..=n).step_by(((n - k0) / 8).max(1)).map(|k| format!("{k}:{:.1e}", dev[k])).collect();
            println!("    deviation by knot: {}", ks.join(" "));
        }
    }
}

/// The paper's Fig. 2 for the first iteration of this solve: each step size's cost (filled when
/// accepted), against the iterate's cost, the α = 0 candidate's and the target's.
fn fig2(report: &hilqr::solver::SolveReport<StanceSet>, t: f64, path: &std::path::Path) -> Result<(), String> {
    use plotters::prelude::*;
    let (Some(seed), Some(first)) = (report.history.first(), report.history.get(1)) else { return Err("no iteration".into()) };
    let ls = first.line_search.as_slice();
    let steps: Vec<(f64, f64, bool)> = ls
        .iter()
        .filter_map(|o| match o.candidate {
            Candidate::Step(a) if a > 0.0 && o.cost.is_finite() => Some((a.log2(), o.cost, o.accepted)),
            _ => None,
        })
        .collect();
    let level = |want: fn(&Candidate) -> bool| ls.iter().find(|o| want(&o.candidate)).map(|o| o.cost).filter(|c| c.is_finite());
    let zero = level(|c| *c == Candidate::Step(0.0));
    let target = level(|c| *c == Candidate::Reference);
    if steps.is_empty() {
        return Err("the first line search has no step size with a cost".into());
    }
    let lines: Vec<(&str, f64, RGBColor)> =
        [("iterate", Some(seed.cost), BLACK), ("α = 0", zero, RGBColor(200, 80, 0)), ("target", target, RGBColor(0, 110, 180))]
            .into_iter()
            .filter_map(|(n, c, col)| c.map(|c| (n, c, col)))
            .collect();
    let ys = steps.iter().map(|s| s.1).chain(lines.iter().map(|l| l.1));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let pad = (hi - lo).max(1.0) * 0.08;
    let x0 = steps.iter().map(|s| s.0).fold(0.0, f64::min) - 0.5;
    let err = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    let root = SVGBackend::new(path, (800, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("line search of the first iteration at t = {t:.3} s (filled: accepted)"), ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..0.5, (lo - pad)..(hi + pad))
        .map_err(err)?;
    chart.configure_mesh().x_desc("log2 of the step size α").y_desc("cost J").draw().map_err(err)?;
    for &(name, c, col) in &lines {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0, c), (0.5, c)], col.stroke_width(1))))
            .map_err(err)?
            .label(format!("{name}: {c:.0}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(1)));
    }
    chart.draw_series(LineSeries::new(steps.iter().map(|s| (s.0, s.1)), RGBColor(90, 90, 90).stroke_width(1))).map_err(err)?;
    chart
        .draw_series(
            steps.iter().map(|&(x, y, ok)| Circle::new((x, y), 5, if ok { RGBColor(0, 150, 60).filled() } else { RGBColor(0, 150, 60).stroke_width(2) })),
        )
        .map_err(err)?;
    chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(err)?;
    root.present().map_err(err)
}

/// The iteration history with every line-search candidate, as JSON.
fn history_json(report: &hilqr::solver::SolveReport<StanceSet>) -> String {
    let num = |x: f64| if x.is_finite() { x.to_string() } else { "null".into() };
    let iterations: Vec<String> = report
        .history
        .iter()
        .map(|h| {
            let candidates: Vec<String> = h
                .line_search
                .as_slice()
                .iter()
                .map(|o| {
                    let alpha = match o.candidate {
                        Candidate::Step(a) => a.to_string(),
                        Candidate::Reference => "\"reference\"".into(),
                    };
                    format!("{{\"alpha\":{alpha},\"cost\":{},\"expected_reduction\":{},\"accepted\":{}}}", num(o.cost), num(o.expected), o.accepted)
                })
                .collect();
            format!(
                "{{\"iteration\":{},\"cost\":{},\"alpha\":{},\"mu\":{},\"candidates\":[{}]}}",
                h.iteration,
                num(h.cost),
                num(h.alpha),
                num(h.mu),
                candidates.join(",")
            )
        })
        .collect();
    format!("[{}]", iterations.join(","))
}

fn detail(mpc: &Mpc, report: &hilqr::solver::SolveReport<StanceSet>) {
    println!("  history (iteration, cost, δJ, α, μ, modes):");
    for h in &report.history {
        let modes: Vec<String> = h.modes.as_slice().iter().map(|m| format!("{:04b}", m.0)).collect();
        println!("    {:2} {:10.2} {:10.3e} {:.4} {:.1e} {}", h.iteration, h.cost, h.dj, h.alpha, h.mu, modes.join(" "));
        // The line search of this iteration (the paper's Fig. 2): each candidate's cost.
        for o in h.line_search.as_slice() {
            let name = match o.candidate {
                Candidate::Step(a) => format!("α {a:.3e}"),
                Candidate::Reference => "reference".into(),
            };
            println!(
                "         {name:>11}  cost {:10.2}  expected reduction {:10.3e}  {}",
                o.cost,
                o.expected,
                if o.accepted { "accepted" } else { "rejected" }
            );
        }
    }
    let solver = &mpc.problem.solver;
    let buf = solver.reference_rollout();
    let t = &buf.traj;
    let mut sum = planner::CostTerms::default();
    println!("  knot  mode  tracking   barrier  stance-forces   base y, z, vy (world)  (every 5th knot)");
    for k in 0..buf.horizon() {
        let c = solver.cost.terms(k, &t.xs[k], &t.us[k], t.modes[k], t.transitions_before[k], buf.contact_force(k));
        sum.tracking += c.tracking;
        sum.barrier += c.barrier;
        sum.stance_forces += c.stance_forces;
        if k % 5 == 0 {
            let x = &t.xs[k];
            let (_, v) = mpc.problem.solver.system.chart().state_from_model(x);
            println!("  {k:4}  {:04b} {:9.2} {:9.2} {:9.2}   {:6.3} {:6.3} {:6.2}", t.modes[k].0, c.tracking, c.barrier, c.stance_forces, x[1], x[2], v[1]);
        }
    }
    let n = buf.horizon();
    let terminal = hilqr::cost::Cost::terminal_in_mode(&solver.cost, &t.xs[n], t.modes[n], t.transitions_before[n]);
    println!("  sums: tracking {:.2}, barrier {:.2}, stance forces {:.2}, terminal {:.2}", sum.tracking, sum.barrier, sum.stance_forces, terminal);
}
