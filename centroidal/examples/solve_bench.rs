//! Solve times of both baselines on the QPs of a real trot: each controller drives
//! `sim::Simulator` through the trot example's run (stand 0.5 s, ramp to 0.2 m/s, 10 s), and
//! every solve's set-up (reference, condensing, QP data) and QP (clarabel set-up + iterations)
//! are timed with `Instant`. Medians are the figures the issue's goals are about (Convex MPC
//! ≤ 2 ms, Instant QP ≤ 0.3 ms, set-up plus QP).
//!
//! ```sh
//! cargo run --release -p centroidal --example solve_bench -- [--json] [--repeat 3]
//! ```

use centroidal::{Locomotion, PlannerKind, Settings};
use sim::{MotorCommand, MotorTarget, SimParams, Simulator};

fn to_sim(c: &centroidal::Command) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..12 {
        m.motors[i] = MotorTarget { q: c.q[i], dq: c.dq[i], tau: c.tau[i], kp: c.kp[i], kd: c.kd[i] };
    }
    m
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let json = args.iter().any(|a| a == "--json");
    let repeat: usize = args.iter().position(|a| a == "--repeat").and_then(|i| args.get(i + 1)).map(|s| s.parse()).transpose()?.unwrap_or(3);
    let mut out = serde_json::Map::new();
    for (name, planner) in [("convex_mpc", PlannerKind::ConvexMpc), ("instant_qp", PlannerKind::InstantQp)] {
        let (mut total, mut build, mut qp, mut iters) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut failures = 0;
        for _ in 0..repeat {
            let mut sim = Simulator::a1(SimParams::default())?;
            let mut state = sim.stand_state(&robot::STAND_POSE, 0.0)?;
            let mut ctl = Locomotion::new(Settings::for_planner(planner))?;
            let mut mask = state.contact_mask;
            for k in 0..10_000u64 {
                let c = ctl.step(k as f64 * sim.params().dt, &state.q, &state.v, mask);
                if ctl.stats.last_qp_ns > 0 {
                    let (b, q) = (ctl.stats.last_build_ns as f64 * 1e-3, ctl.stats.last_qp_ns as f64 * 1e-3);
                    build.push(b);
                    qp.push(q);
                    total.push(b + q);
                    let it = match planner {
                        PlannerKind::ConvexMpc => ctl.mpc.qp.iterations,
                        PlannerKind::InstantQp => ctl.iqp.qp.iterations,
                    };
                    iters.push(it as f64);
                }
                mask = sim.step(&mut state, &to_sim(&c))?.contact_mask;
            }
            failures += ctl.stats.failures;
        }
        let n = total.len();
        let pct = |x: &mut Vec<f64>, p: f64| robot::stats::percentile(x, p).unwrap_or(f64::NAN);
        let (t50, t99, tmax) = (pct(&mut total, 0.5), pct(&mut total, 0.99), pct(&mut total, 1.0));
        let (b50, q50) = (pct(&mut build, 0.5), pct(&mut qp, 0.5));
        let it50 = pct(&mut iters, 0.5);
        if !json {
            println!("{name}: {n} solves, median {t50:.1} µs (set-up {b50:.1} + QP {q50:.1}), p99 {t99:.1} µs, max {tmax:.1} µs, median iterations {it50}, failures {failures}");
        }
        out.insert(
            name.into(),
            serde_json::json!({ "solves": n, "median_us": t50, "median_build_us": b50, "median_qp_us": q50, "p99_us": t99, "max_us": tmax, "median_iterations": it50, "failures": failures }),
        );
    }
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}
