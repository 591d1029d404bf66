//! Estimator accuracy against the simulator's ground truth under its default sensor-noise profile
//! (sim's `NoiseProfile`), bounded near the published figures (README "Estimator vs ground truth",
//! `cargo run --release -p estimator --example estimator_eval -- --json`): stand height error
//! 3e-5 m, velocity RMS 0.0010 m/s; stepping in place 0.0012 m/s.
//!
//! Margins: the runs are seeded, so the figures move only when the filter, the simulator or the
//! noise profile changes; +50 % on the velocity RMS and 3× on the height error (a figure of tens
//! of µm) leave room for such retuning, while an estimate 0.1 mm high or with a 1.5 mm/s velocity
//! bias fails (the old bounds, 5 mm and 20-50 mm/s, passed both).

#[path = "../examples/estimator_eval/harness.rs"]
mod harness;

/// Published: max height error after the first second 3e-5 m; velocity RMS 0.0010 m/s.
const STAND_HEIGHT_M: f64 = 3e-5;
const STAND_VEL_RMS_MPS: f64 = 0.0010;
/// Published: velocity RMS stepping in place 0.0012 m/s.
const STEPPING_VEL_RMS_MPS: f64 = 0.0012;

#[test]
fn standing_10_s_height_and_velocity_errors_near_the_published_figures() {
    let a = harness::run(harness::STAND_10S, harness::stand);
    eprintln!("stand: height error {:.6} m, velocity RMS {:.5} m/s", a.max_height_err_m, a.vel_rms_mps);
    assert!(a.max_height_err_m <= 3.0 * STAND_HEIGHT_M, "height error {} m (published {STAND_HEIGHT_M})", a.max_height_err_m);
    assert!(a.vel_rms_mps <= 1.5 * STAND_VEL_RMS_MPS, "velocity RMS {} m/s (published {STAND_VEL_RMS_MPS})", a.vel_rms_mps);
}

#[test]
fn stepping_in_place_velocity_rms_near_the_published_figure() {
    let a = harness::run(harness::STEPPING_6S, harness::stepping);
    eprintln!("stepping: velocity RMS {:.5} m/s", a.vel_rms_mps);
    assert!(a.liftoffs >= 10, "the schedule must actually lift feet: {} liftoffs", a.liftoffs);
    assert!(a.true_speed_rms_mps > 0.02, "the base must move: {}", a.true_speed_rms_mps);
    assert!(a.vel_rms_mps <= 1.5 * STEPPING_VEL_RMS_MPS, "velocity RMS {} m/s (published {STEPPING_VEL_RMS_MPS})", a.vel_rms_mps);
}

#[test]
fn all_feet_unloaded_for_150_ms_sets_degraded_and_touchdown_clears_it_within_half_a_second() {
    let a = harness::run(harness::DROP_150MS, harness::stand);
    let (air_from, air_to) = a.airborne[0];
    assert!(air_to - air_from >= 0.14, "airborne {air_from}..{air_to}");
    let on = a.degraded_on_off.iter().find(|(_, on)| *on).expect("degraded set");
    assert!(on.0 <= air_from + 0.01, "degraded set at {} (airborne from {air_from})", on.0);
    let set_at = on.0;
    let off = a.degraded_on_off.iter().find(|(t, on)| !*on && *t > set_at).expect("degraded cleared");
    assert!(off.0 - air_to < 0.5, "cleared {} s after touchdown", off.0 - air_to);
}
