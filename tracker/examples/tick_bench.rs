//! Cost of one tracker tick (the tracking law on a 64-knot plan and on the stand reference,
//! including the motor split), measured in-process: median and p99 of ≥ 5 runs of 10 000 ticks.
//!
//! `cargo run --release -p tracker --example tick_bench -- --json`

use std::time::Instant;

use msgs::{EstimatedState, Trajectory};
use tracker::sway::SwayPlanner;
use tracker::{StandConfig, StandPlanner, TrackingLaw};

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let sp = StandPlanner::new(&StandConfig::default()).expect("stand");
    let stand = sp.anchored(0.0, 0.0, 0.0);
    let mut sway = SwayPlanner::new(stand.clone()).expect("sway");
    let mut plan = Trajectory::new_boxed();
    sway.fill(&mut plan, 1_000_000_000, 1_000_000_000, 0.01, 2.0, 64, 0.02, 1);
    let model = dynamics::Model::a1().expect("model");
    let map = dynamics::MotorMap::new(&model).expect("map");
    let mut law = TrackingLaw::new(model, map);
    let mut e = EstimatedState::default();
    e.contact_mask = 0b1111;
    let mut q = stand.q;
    q[1] += 0.003;
    e.set_from_qv(&q, &[0.0; 18]);
    let (mut plan_us, mut stand_us) = (Vec::new(), Vec::new());
    let calls = 10_000u64;
    for _run in 0..7 {
        let t0 = Instant::now();
        let mut acc = 0.0;
        for i in 0..calls {
            e.robot_time_ns = 1_000_000_000 + (i % 1000) * 1_000_000;
            acc += law.track(&plan, std::hint::black_box(&e)).expect("in plan").motors[0].tau;
        }
        plan_us.push(t0.elapsed().as_secs_f64() * 1e6 / calls as f64);
        let t0 = Instant::now();
        for _ in 0..calls {
            acc += law.stand(&stand, std::hint::black_box(&e)).motors[0].tau;
        }
        stand_us.push(t0.elapsed().as_secs_f64() * 1e6 / calls as f64);
        std::hint::black_box(acc);
    }
    robot::stats::sort(&mut plan_us);
    robot::stats::sort(&mut stand_us);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("tracker tick (law + motor split), median of 7 runs of {calls} ticks; load {}", load.split_whitespace().next().unwrap_or("?"));
    println!("  following a 64-knot plan (interpolated): {:.2} µs (min {:.2}, max {:.2})", median(&plan_us), plan_us[0], plan_us[plan_us.len() - 1]);
    println!("  stand reference:                         {:.2} µs (min {:.2}, max {:.2})", median(&stand_us), stand_us[0], stand_us[stand_us.len() - 1]);
    if json {
        println!("{{\"plan_tick_us\":{:.3},\"stand_tick_us\":{:.3},\"runs\":7,\"calls\":{calls}}}", median(&plan_us), median(&stand_us));
    }
}

fn median(sorted: &[f64]) -> f64 {
    robot::stats::percentile_sorted(sorted, 0.5).unwrap_or(f64::NAN)
}
