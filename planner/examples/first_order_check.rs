//! The first-order check behind the planner README's diagnosis of the stalled solves: after
//! `--iterations` iterations from a 0.3 m/s lateral start, one fresh backward pass (μ = 0) and
//! its direction rolled out in the simulator at α = 1 … 1e-5 and α = 0. For a correct
//! linearisation of a consistent rollout, J(α = 0) equals the iterate's cost and
//! actual/predicted δJ(α) tends to 1 as α → 0.
//!
//! `cargo run --release -p planner --example first_order_check -- [--iterations N]
//!   [--hold-per-knot] [--no-split] [--no-force-terms] [--friction MU] [--substeps M]
//!   [--settle] [--foot-slip sticking|free|along-friction|coulomb] [--velocity V]`
use clap::Parser;
use dynamics::StanceSet;
use hilqr::rollout::{BatchRollout, Candidate, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::solver::forward::rollout_cost;
use hilqr::HybridSystem;
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::NQ;
use std::sync::Arc;
#[derive(Parser)]
struct Args {
    /// Iterations before the check.
    #[arg(long, default_value_t = 2)]
    iterations: usize,
    /// Hold the policy's command over each knot's substeps (the backward pass's model).
    #[arg(long)]
    hold_per_knot: bool,
    /// Send the law as pure torque instead of through the motor split.
    #[arg(long)]
    no_split: bool,
    /// Switch the stance-force cost terms off.
    #[arg(long)]
    no_force_terms: bool,
    /// Plant friction coefficient (default: the simulator's 0.8).
    #[arg(long)]
    friction: Option<f64>,
    /// Simulator substeps per 10 ms knot.
    #[arg(long, default_value_t = 10)]
    substeps: usize,
    /// Weight of the friction-pyramid term (default: A1Weights').
    #[arg(long)]
    friction_weight: Option<f64>,
    /// Friction coefficient the plan may use (default: A1Weights').
    #[arg(long)]
    plan_friction: Option<f64>,
    /// Settle the start onto its stance set first, as the MPC does (stance feet at rest).
    #[arg(long)]
    settle: bool,
    /// The backward pass's stance feet: sticking, free (the default), along-friction or coulomb.
    #[arg(long, default_value = "free")]
    foot_slip: String,
    /// Lateral start velocity, m/s.
    #[arg(long, default_value_t = 0.3)]
    velocity: f64,
}

fn main() {
    let args = Args::parse();
    let a1 = A1::a1().unwrap();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let (split, sub, forces, iters) = (!args.no_split, args.substeps, !args.no_force_terms, args.iterations);
    let mut s = ProblemSettings { max_iterations: iters, substeps: sub, ..ProblemSettings::default() };
    s.rollout.motor_split = split;
    s.foot_slip = match args.foot_slip.as_str() {
        "sticking" => planner::FootSlip::Sticking,
        "free" => planner::FootSlip::Free,
        "along-friction" => planner::FootSlip::AlongFriction,
        "coulomb" => planner::FootSlip::Coulomb,
        other => panic!("--foot-slip {other}: sticking, free or along-friction"),
    };
    s.rollout.policy_every_substep = !args.hold_per_knot;
    if let Some(mu) = args.friction {
        s.rollout.plant.contact.friction = mu;
    }
    if !forces {
        s.weights.normal_force_weight = 0.0;
        s.weights.friction_weight = 0.0;
    }
    if let Some(w) = args.friction_weight {
        s.weights.friction_weight = w;
    }
    if let Some(mu) = args.plan_friction {
        s.weights.friction_coefficient = mu;
    }
    let mut p = TrackingProblem::stand(&a1, &s, Some(pool.clone())).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = args.velocity;
    if args.settle {
        x0 = planner::StartProjector::new(&a1).settle(&x0, StanceSet::ALL4).unwrap().0;
    }
    let r = p.solve(&x0, StanceSet::ALL4).unwrap();
    println!("foot slip {:?}", s.foot_slip);
    println!(
        "policy every substep {}, motor split {split}, {sub} substeps, force terms {forces}, plant μ {}: {:?}, cost {:.4} after {} iterations",
        s.rollout.policy_every_substep, s.rollout.plant.contact.friction, r.status, r.cost, r.iterations
    );
    let red = p.solver.compute_gains().unwrap();
    let traj = p.solver.trajectory().clone();
    let j0 = traj.cost;
    let gains = p.solver.gains().clone();
    let st = p.solver.settings;
    let alphas = [1.0, 0.1, 0.01, 0.001, 0.0001, 0.00001, 0.0];
    let candidates: Vec<Candidate> = alphas.iter().map(|&a| Candidate::Step(a)).collect();
    let engine = p.solver.rollout_engine();
    let n = traj.horizon();
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: 16, forces_per_knot: engine.forces_per_knot() };
    let mut slots: Vec<_> = candidates
        .iter()
        .map(|_| RolloutSlot::new(&shape, PolicyScratch::new(a1.create_data(), 64, n), engine.create_workspace(&shape), StanceSet::ALL4))
        .collect();
    let spec = RolloutSpec { t0: 0.0, dt: traj.dt, substeps: st.substeps, x0, mode0: StanceSet::ALL4 };
    let batch = PolicyBatch {
        system: &a1,
        integrator: &st.integrator,
        rule: st.extension,
        iterate: (&traj, &gains, 999),
        reference: None,
        candidates: &candidates,
        budget: None,
    };
    engine.rollout_batch(Some(&pool), &spec, &batch, &mut slots);
    let j_zero = rollout_cost(&p.solver.cost, &mut slots[alphas.len() - 1].buffer);
    {
        let b = &slots[alphas.len() - 1].buffer;
        for k in 0..n {
            let f = b.contact_force(k);
            let r: Vec<String> = (0..4)
                .map(|i| {
                    let (fx, fy, fz) = (f[3 * i], f[3 * i + 1], f[3 * i + 2]);
                    if fz > 1e-6 {
                        format!("{:.2}", (fx * fx + fy * fy).sqrt() / fz)
                    } else {
                        "-".into()
                    }
                })
                .collect();
            println!("knot {k:2} mode {:?} friction use {}", b.traj.modes[k], r.join(" "));
        }
    }
    println!("J(iterate) {j0:.6}, J(alpha=0 rollout) {j_zero:.6}; predicted dJ(1) {:.4e}", red.at(1.0));
    for (i, &a) in alphas.iter().enumerate() {
        let c = rollout_cost(&p.solver.cost, &mut slots[i].buffer);
        let dx0: f64 = (0..n).map(|k| a1.difference(&traj.xs[k], &slots[i].buffer.traj.xs[k]).norm()).fold(0.0, f64::max);
        println!(
            "alpha {a:>6}: actual dJ {:+.4e} (vs alpha0 {:+.4e}) predicted {:+.4e}  ratio {:.3}  max|dx| {dx0:.3e} events {}",
            c - j0,
            c - j_zero,
            red.at(a),
            (c - j_zero) / red.at(a),
            slots[i].buffer.traj.transition_count()
        );
    }
}
