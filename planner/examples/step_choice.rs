//! Chooses the discrete step and the substep size from measured one-knot prediction errors
//! against the simulator rollout engine (planner.md M2): every step model × substep size at a
//! stand, a two-foot stance, a touchdown and a liftoff knot, 8 perturbations each; prints the
//! median relative error per cell (`--json`: one object on the last line).

use clap::Parser;
use planner::prediction::{one_knot_error, standard_cases, standard_perturbation};
use planner::{SimRollout, SimRolloutSettings, Stand, StepModel, A1};
use hilqr::{StepLinearization, TransitionLinearization};

#[derive(Parser)]
struct Args {
    /// Print one JSON object on the last line.
    #[arg(long)]
    json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let args = Args::parse();
    let mut a1 = A1::a1().expect("model");
    let stand = Stand::new(&a1, &robot::STAND_POSE).expect("stand");
    let cases = standard_cases(&a1, &stand);
    let mut rows = Vec::new();
    let variants = [
        (StepModel::AccelerationTrapezoid, StepLinearization::EventAtEnd),
        (StepModel::ProjectedEuler, StepLinearization::EventAtEnd),
        (StepModel::ProjectedTrapezoid, StepLinearization::EventAtEnd),
        (StepModel::ProjectedTrapezoid, StepLinearization::Exact),
    ];
    for (kind, placement) in variants {
        a1.settings.step = kind;
        for substeps in [10usize, 5, 2] {
            let engine = SimRollout::new(&a1, SimRolloutSettings::default()).expect("engine");
            let mut cells = serde_json::Map::new();
            let mut line = format!("{kind:?} {placement:?} {:>2} ms:", 10 / substeps);
            for (name, case) in &cases {
                let errs: Vec<f64> = (1..=8)
                    .filter_map(|s| {
                        let (dx, du) = standard_perturbation(s as f64);
                        one_knot_error(&a1, &engine, TransitionLinearization::Saltation, placement, 0.01, substeps, case, &dx, &du).ok().map(|e| e.relative)
                    })
                    .collect();
                let events = one_knot_error(&a1, &engine, TransitionLinearization::Saltation, placement, 0.01, substeps, case, &standard_perturbation(1.0).0, &standard_perturbation(1.0).1).map(|e| e.events).unwrap_or(0);
                let m = if errs.is_empty() { f64::NAN } else { median(errs) };
                line += &format!("  {name} {m:.3} ({events} ev)");
                cells.insert(name.to_string(), serde_json::json!({ "median_relative_error": m, "events": events }));
            }
            println!("{line}");
            rows.push(serde_json::json!({ "step": format!("{kind:?}"), "event_placement": format!("{placement:?}"), "substep_ms": 10 / substeps, "cases": cells }));
        }
    }
    // Substep size over a whole horizon: the target's gain schedule in closed loop from a
    // lateral start, 50 knots, at 2 and 5 ms substeps against the 1 ms plant.
    a1.settings.step = StepModel::ProjectedTrapezoid;
    let mut horizon = Vec::new();
    for vy in [0.3, 1.0] {
        let run = |substeps: usize| {
            let settings = planner::ProblemSettings { substeps, max_iterations: 0, ..Default::default() };
            let mut p = planner::TrackingProblem::stand(&a1, &settings, None).expect("problem");
            let mut x0 = p.stand.x;
            x0[robot::NQ + 1] = vy;
            p.solve(&x0, dynamics::StanceSet::ALL4).expect("rollout");
            (p.solver.trajectory().clone(), p.stand.x)
        };
        let (plant, stand_x) = run(10);
        let excursion = plant.xs.iter().map(|x| hilqr::HybridSystem::difference(&a1, &stand_x, x).norm()).fold(0.0, f64::max);
        for substeps in [5usize, 2] {
            let (t, _) = run(substeps);
            let dev = plant.xs.iter().zip(&t.xs).map(|(a, b)| hilqr::HybridSystem::difference(&a1, a, b).norm()).fold(0.0, f64::max);
            let same_modes = plant.modes.iter().zip(&t.modes).filter(|(a, b)| a == b).count();
            println!("closed loop 0.5 s from {vy} m/s: {} ms substeps deviate from 1 ms by {dev:.4} at most (excursion {excursion:.3}, ratio {:.3}); modes agree at {same_modes}/{} knots", 10 / substeps, dev / excursion, plant.modes.len());
            horizon.push(serde_json::json!({ "lateral_velocity": vy, "substep_ms": 10 / substeps, "max_deviation": dev, "excursion": excursion, "modes_agree": same_modes, "knots": plant.modes.len() }));
        }
    }
    if args.json {
        println!("{}", serde_json::json!({ "knot_dt_s": 0.01, "perturbations": 8, "rows": rows, "horizon": horizon }));
    }
}
