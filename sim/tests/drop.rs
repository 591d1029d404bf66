//! A robot dropped from 0.3 m lands (inelastically: velocity-level contact), comes to rest, and
//! never sinks deeper than the penetration tolerance — the speculative contact stops feet at the
//! surface and the Baumgarte term removes what the linearisation leaves. A position-level
//! or missing contact would let the feet sink at touchdown (≈ 2.4 m/s · 1 ms ≈ 2.4 mm per step).

use sim::{MotorCommand, SimParams, Simulator};

#[test]
fn a_dropped_robot_comes_to_rest_with_penetration_within_the_tolerance() {
    let params = SimParams::default();
    let tolerance = params.contact.penetration_tolerance;
    let mut sim = Simulator::a1(params).unwrap();
    let mut state = sim.stand_state(&robot::STAND_POSE, 0.3).unwrap();
    assert_eq!(state.contact_mask, 0);
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    let mut touchdown = None;
    let mut deepest: f64 = 0.0;
    let mut peak_force: f64 = 0.0;
    for k in 0..3000 {
        let r = sim.step(&mut state, &hold).unwrap();
        assert!(r.fault.is_none());
        deepest = deepest.max(r.max_penetration);
        peak_force = peak_force.max(r.contact_force.iter().map(|f| f.z).sum());
        if touchdown.is_none() && state.contact_mask != 0 {
            touchdown = Some(k);
        }
    }
    // Free fall of 0.3 m takes √(2·0.3/9.81) ≈ 247 ms.
    let td = touchdown.expect("the robot lands");
    assert!((235..=260).contains(&td), "touchdown at step {td}");
    assert!(peak_force > 3.0 * 12.8 * 9.81, "an impact, not a soft landing: {peak_force} N");
    assert!(deepest <= tolerance, "penetration {deepest} m beyond the tolerance {tolerance} m");
    assert_eq!(state.contact_mask, 0b1111);
    assert!(state.v.amax() < 1e-3, "at rest after 3 s: |v|max = {}", state.v.amax());
    let r = sim.last_report();
    assert!(r.max_penetration <= 1e-6, "resting penetration {}", r.max_penetration);
}
