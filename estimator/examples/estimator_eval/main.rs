//! Accuracy of the estimator against the simulator's ground truth, and its update cost.
//!
//! `cargo run --release -p estimator --example estimator_eval -- --json`

#[path = "harness.rs"]
mod harness;

fn main() {
    let json = std::env::args().any(|a| a == "--json");
    let stand = harness::run(harness::STAND_10S, harness::stand);
    let stepping = harness::run(harness::STEPPING_6S, harness::stepping);
    let drop = harness::run(harness::DROP_150MS, harness::stand);
    println!("estimator vs ground truth (default sensor-noise profile)");
    println!("  stand 10 s:    height error {:.4} m (max after 1 s {:.4} m), velocity RMS {:.4} m/s", stand.final_height_err_m, stand.max_height_err_m, stand.vel_rms_mps);
    println!(
        "  stepping 6 s:  velocity RMS {:.4} m/s ({} true liftoffs, true speed RMS {:.3} m/s)",
        stepping.vel_rms_mps, stepping.liftoffs, stepping.true_speed_rms_mps
    );
    println!("  drop 0.11 m:   airborne {:?}, degraded on/off {:?}", drop.airborne, drop.degraded_on_off);
    println!("  update:        {:.2} µs median (this build)", stand.update_us);
    if json {
        println!(
            "{{\"stand_height_err_m\":{:.5},\"stand_max_height_err_m\":{:.5},\"stand_vel_rms_mps\":{:.5},\"stepping_vel_rms_mps\":{:.5},\"update_us\":{:.3}}}",
            stand.final_height_err_m, stand.max_height_err_m, stand.vel_rms_mps, stepping.vel_rms_mps, stand.update_us
        );
    }
}
