//! Faithfulness of the Trajectory encoding: the same trot with the leg control in-process and
//! through the published plan and the tracker's law (see `core.rs`).
//!
//! ```sh
//! cargo run --release -p baselines --example faithful -- [--planner mpc|iqp] [--duration 10] [--lookahead-ms 0]
//! ```
//! Prints one JSON object per planner.

#[path = "core.rs"]
mod faithful_core;

use centroidal::PlannerKind;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let duration: f64 = arg("--duration").map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    // 0 by default: the encoding alone (the in-process command targets the sample's reference).
    let lookahead_ms: f64 = arg("--lookahead-ms").map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let kinds: Vec<PlannerKind> = match arg("--planner").as_deref() {
        None => vec![PlannerKind::ConvexMpc, PlannerKind::InstantQp],
        Some("mpc") => vec![PlannerKind::ConvexMpc],
        Some("iqp") => vec![PlannerKind::InstantQp],
        Some(o) => return Err(format!("--planner mpc|iqp, not {o}").into()),
    };
    for kind in kinds {
        let c = faithful_core::compare(kind, duration, lookahead_ms * 1e-3)?;
        println!(
            "{{\"planner\":\"{}\",\"duration_s\":{duration},\"board_lookahead_ms\":{lookahead_ms},\"ticks\":{},\"max_knot0_torque_diff_nm\":{:e},\"clamped_ticks\":{},\"max_knot1_torque_rms_diff_nm\":{:.4},\"max_base_position_diff_m\":{:.6},\"final_base_position_diff_m\":{:.6},\"distance_in_process_m\":{:.4},\"distance_tracker_m\":{:.4},\"fell\":{}}}",
            if kind == PlannerKind::ConvexMpc { "convex_mpc" } else { "instant_qp" },
            c.ticks, c.max_knot0_torque_diff, c.clamped_ticks, c.max_knot1_torque_rms_diff, c.max_base_position_diff_m, c.final_base_position_diff_m, c.distance_in_process_m, c.distance_tracker_m, c.fell
        );
    }
    Ok(())
}
