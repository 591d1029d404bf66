//! Estimator accuracy against the simulator's ground truth under its default sensor-noise profile
//! (sim's `NoiseProfile`): the bounds of the issue. A filter with a wrong frame, a wrong sign in a
//! measurement or a bad contact trust would miss them by orders of magnitude.

#[path = "../examples/estimator_eval/harness.rs"]
mod harness;

#[test]
fn standing_10_s_height_within_5_mm_and_velocity_rms_within_2_cm_per_s() {
    let a = harness::run(harness::STAND_10S, harness::stand);
    assert!(a.max_height_err_m <= 0.005, "height error {}", a.max_height_err_m);
    assert!(a.vel_rms_mps <= 0.02, "velocity RMS {}", a.vel_rms_mps);
}

#[test]
fn stepping_in_place_velocity_rms_within_5_cm_per_s() {
    let a = harness::run(harness::STEPPING_6S, harness::stepping);
    assert!(a.liftoffs >= 10, "the schedule must actually lift feet: {} liftoffs", a.liftoffs);
    assert!(a.true_speed_rms_mps > 0.02, "the base must move: {}", a.true_speed_rms_mps);
    assert!(a.vel_rms_mps <= 0.05, "velocity RMS {}", a.vel_rms_mps);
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
