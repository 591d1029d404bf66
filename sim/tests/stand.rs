//! A PD stand at [0, 0.9, −1.8] (Unitree's real-robot stance gains) holds for 10 s: the feet do
//! not creep and the trunk does not drift. A contact solver that lets sticking feet slip a
//! little every step (an unconverged Gauss–Seidel, a missing warm start) fails the 1 mm bound.

use sim::{MotorCommand, SimParams, Simulator};

#[test]
fn pd_stand_holds_ten_seconds_with_less_than_a_millimetre_of_drift() {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let mut state = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    let feet0 = sim.foot_positions(&state).unwrap();
    let weight = sim.model().total_mass() * 9.81;
    let mut base_after_settling = None;
    for k in 0..10_000 {
        let r = sim.step(&mut state, &hold).unwrap();
        assert!(r.fault.is_none() && r.invalid_command_mask == 0);
        if k >= 10 {
            assert_eq!(r.contact_mask, 0b1111, "step {k}: a foot lost contact");
        }
        if k == 999 {
            base_after_settling = Some(state.base_position());
        }
    }
    let r = sim.last_report();
    let fz: f64 = r.contact_force.iter().map(|f| f.z).sum();
    assert!((fz - weight).abs() < 1e-3 * weight, "feet carry the weight: {fz} vs {weight}");
    let feet = sim.foot_positions(&state).unwrap();
    for i in 0..4 {
        let slip = (feet[i] - feet0[i]).xy().norm();
        assert!(slip < 1e-3, "foot {i} slid {slip} m over 10 s");
    }
    let drift = (state.base_position() - base_after_settling.unwrap()).norm();
    assert!(drift < 1e-3, "trunk drifted {drift} m from 1 s to 10 s");
    // Settled height: the stand pose sags under the PD gains but stays a stand.
    assert!(state.q[2] > 0.24 && state.q[2] < 0.29, "trunk height {}", state.q[2]);
    assert!(state.v.amax() < 1e-4, "at rest: |v|max = {}", state.v.amax());
}
