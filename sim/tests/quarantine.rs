//! NaN containment: a NaN or infinite motor command drives nothing and is reported, the other
//! motors keep working and the state stays finite; a step that would produce a runaway state is
//! rolled back and reported (rapier's quarantine), never stored.

use sim::{MotorCommand, SimParams, Simulator, StepFault};

#[test]
fn a_nan_command_is_contained_and_reported_per_motor() {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let good = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    let mut bad = good;
    bad.motors[2].q = f64::NAN;
    bad.motors[7].tau = f64::INFINITY;
    bad.motors[9].kp = -3.0;
    bad.motors[4].kd = 1e6; // beyond what the board's wire format can carry
    for _ in 0..300 {
        let r = sim.step(&mut s, &bad).unwrap();
        assert_eq!(r.invalid_command_mask, (1 << 2) | (1 << 4) | (1 << 7) | (1 << 9));
        assert_eq!(r.applied_torque[2], 0.0);
        assert_eq!(r.applied_torque[7], 0.0);
        assert!(r.applied_torque[0] != 0.0, "valid motors still drive");
        assert!(r.fault.is_none());
    }
    assert!(s.is_valid());
    // A NaN state is refused with a typed error, not a panic.
    let mut broken = s.clone();
    broken.v[3] = f64::NAN;
    assert!(sim.step(&mut broken, &good).is_err());
}

#[test]
fn a_runaway_step_is_rolled_back_and_reported() {
    let params = SimParams { max_speed: 5.0, ..SimParams::default() };
    let mut sim = Simulator::a1(params).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.5).unwrap();
    s.v[2] = -4.999; // within the limit; gravity pushes it over
    let before = s.clone();
    let r = sim.step(&mut s, &MotorCommand::ZERO).unwrap();
    assert_eq!(r.fault, Some(StepFault::NonFiniteState));
    assert_eq!(s.q, before.q);
    assert_eq!(s.v, before.v);
    assert_eq!(s.tick, before.tick + 1);
}
