//! Trot in-process: `sim::Simulator` at 1 kHz driven directly by one baseline (no IPC).
//!
//! Stand 0.5 s, trot accelerating to 0.2 m/s, 10 s in all. Prints fell (`robot::fall`), mean
//! forward speed over the steady part (t ≥ 3 s, after the ramp and the settling), lateral drift
//! (final and largest lateral offset from the start, start heading), max foot slip (horizontal
//! travel of a foot while in contact, summed per foot as the sim_bridge referee does).
//!
//! ```sh
//! cargo run --release -p centroidal --example trot -- --planner mpc|iqp [--push 0.5 --push-at 5.0]
//!     [--contact actual|schedule] [--duration 10] [--json]
//! ```
//! A push is a change of the base's linear velocity (world +y by default), applied before the
//! step of its tick as `sim::ScenarioRunner` applies a scenario's `[[push]]`.

use centroidal::{Locomotion, PlannerKind, Settings};
use nalgebra::Vector3;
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
    let arg = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let json = args.iter().any(|a| a == "--json");
    let planner = match arg("--planner").as_deref() {
        None | Some("mpc") => PlannerKind::ConvexMpc,
        Some("iqp") => PlannerKind::InstantQp,
        Some(other) => return Err(format!("--planner mpc|iqp, not {other}").into()),
    };
    let push: f64 = arg("--push").map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let push_at: f64 = arg("--push-at").map(|s| s.parse()).transpose()?.unwrap_or(5.0);
    let duration: f64 = arg("--duration").map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let steady_from = 3.0;

    let mut sim = Simulator::a1(SimParams::default())?;
    let dt = sim.params().dt;
    let mut state = sim.stand_state(&robot::STAND_POSE, 0.0)?;
    let mut settings = Settings::for_planner(planner);
    // Contact variant: `--contact actual` (sensed contact overrides the schedule where they
    // disagree) or `--contact schedule` (the schedule is the truth); each planner's default otherwise.
    match arg("--contact").as_deref() {
        None => {}
        Some("actual") => settings.actual_contact = true,
        Some("schedule") => settings.actual_contact = false,
        Some(other) => return Err(format!("--contact actual|schedule, not {other}").into()),
    }
    let mut ctl = Locomotion::new(settings)?;
    let ground = sim.params().contact.ground_height;

    let p0 = state.base_position();
    let yaw0 = robot::attitude::yaw(&{
        let r = state.base_rotation();
        [r.i, r.j, r.k, r.w]
    });
    let (mut fell, mut fell_at) = (false, None);
    let (mut x_steady0, mut t_steady0) = (None, 0.0);
    let mut max_lat: f64 = 0.0;
    let mut slip = [0.0f64; 4];
    let mut last_feet: [Option<Vector3<f64>>; 4] = [None; 4];
    let mut mask = state.contact_mask;
    let steps = (duration / dt).round() as u64;
    let mut fallback_at = None;
    for k in 0..steps {
        let t = k as f64 * dt;
        let cmd = ctl.step(t, &state.q, &state.v, mask);
        if cmd.fallback && fallback_at.is_none() {
            fallback_at = Some(t);
        }
        if push != 0.0 && (t - push_at).abs() < 0.5 * dt {
            let body = state.base_rotation().inverse() * Vector3::new(0.0, push, 0.0);
            for a in 0..3 {
                state.v[a] += body[a];
            }
        }
        let report = sim.step(&mut state, &to_sim(&cmd))?;
        mask = report.contact_mask;
        // Referee on the true state after the step.
        let p = state.base_position();
        let d = p - p0;
        let lateral = -yaw0.sin() * d.x + yaw0.cos() * d.y;
        let forward = yaw0.cos() * d.x + yaw0.sin() * d.y;
        max_lat = max_lat.max(lateral.abs());
        let r = state.base_rotation();
        if !fell && robot::fall::fell(&[p.x, p.y, p.z], &[r.i, r.j, r.k, r.w], ground) {
            fell = true;
            fell_at = Some(t);
        }
        let feet = report.foot_position;
        for i in 0..4 {
            let c = mask >> i & 1 == 1;
            if let (true, Some(l)) = (c, last_feet[i]) {
                slip[i] += ((feet[i].x - l.x).powi(2) + (feet[i].y - l.y).powi(2)).sqrt();
            }
            last_feet[i] = c.then_some(feet[i]);
        }
        if x_steady0.is_none() && t + dt >= steady_from {
            x_steady0 = Some(forward);
            t_steady0 = t + dt;
        }
    }
    let p = state.base_position();
    let d = p - p0;
    let forward = yaw0.cos() * d.x + yaw0.sin() * d.y;
    let lateral = -yaw0.sin() * d.x + yaw0.cos() * d.y;
    let t_end = steps as f64 * dt;
    let mean_speed = x_steady0.map(|x0| (forward - x0) / (t_end - t_steady0)).unwrap_or(f64::NAN);
    let max_slip = slip.iter().cloned().fold(0.0, f64::max);
    let name = match planner {
        PlannerKind::ConvexMpc => "convex_mpc",
        PlannerKind::InstantQp => "instant_qp",
    };
    if !json {
        println!("planner {name}: fell {fell} (at {fell_at:?}), fallback at {fallback_at:?}");
        println!("mean forward speed t ≥ {steady_from} s: {mean_speed:.4} m/s, lateral drift {lateral:.4} m (max {max_lat:.4} m), max foot slip {max_slip:.4} m");
        println!("solves {}, failures {}, last error {:?}", ctl.stats.solves, ctl.stats.failures, ctl.last_error);
    }
    println!(
        "{}",
        serde_json::json!({
            "planner": name,
            "contact": if settings.actual_contact { "actual" } else { "schedule" },
            "duration_s": t_end,
            "push_mps": push,
            "push_at_s": if push != 0.0 { Some(push_at) } else { None },
            "fell": fell,
            "fell_at_s": fell_at,
            "fallback_at_s": fallback_at,
            "mean_forward_speed_mps": mean_speed,
            "steady_from_s": steady_from,
            "lateral_drift_m": lateral,
            "max_lateral_dev_m": max_lat,
            "max_foot_slip_m": max_slip,
            "final_height_m": p.z,
            "solves": ctl.stats.solves,
            "solve_failures": ctl.stats.failures,
        })
    );
    Ok(())
}
