//! The motor model: stiff PD gains are stable at 1 ms thanks to the implicit fold; torque
//! saturates at 33.5 N·m; the torque–speed envelope, not a hard clamp, bounds joint speed near
//! the no-load speed of 21 rad/s.

use sim::{MotorCommand, SimParams, SimState, Simulator};

fn airborne(sim: &mut Simulator) -> SimState {
    // High above the ground so that nothing touches during the test.
    sim.stand_state(&robot::STAND_POSE, 5.0).unwrap()
}

#[test]
fn stiff_pd_gains_track_a_step_without_oscillation_at_one_millisecond() {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let mut s = airborne(&mut sim);
    let map = *sim.motor_map();
    // Unitree's simulation gains (kp up to 300, kd 15) and an explicit-Euler-unstable kp.
    let mut target = robot::STAND_POSE;
    target[2] = -1.5; // FR calf step of 0.3 rad
    let cmd = MotorCommand::pd_hold(&target, [180.0, 180.0, 1000.0], [8.0, 8.0, 0.5]);
    let mut peak_speed: f64 = 0.0;
    for _ in 0..500 {
        let r = sim.step(&mut s, &cmd).unwrap();
        assert!(r.fault.is_none());
        peak_speed = peak_speed.max(s.joint_velocities(&map)[2].abs());
    }
    let q = s.joint_positions(&map);
    assert!((q[2] - target[2]).abs() < 0.02, "calf reached its target: {}", q[2]);
    assert!(s.joint_velocities(&map)[2].abs() < 0.5, "and settled");
    assert!(peak_speed < 25.0, "no blow-up: peak {peak_speed} rad/s");
}

#[test]
fn torque_saturates_and_joint_speed_is_bounded_by_the_envelope() {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let mut s = airborne(&mut sim);
    let map = *sim.motor_map();
    // Hip (abduction) of FR driven with a huge feed-forward torque.
    let mut tau = [0.0; 12];
    tau[0] = 500.0;
    let cmd = MotorCommand::torques(&tau);
    let r = sim.step(&mut s, &cmd).unwrap();
    assert_eq!(r.applied_torque[0], robot::TORQUE_LIMIT);
    assert_eq!(r.saturated_mask & 1, 1);
    let mut peak: f64 = 0.0;
    for _ in 0..150 {
        let speed_before = s.joint_velocities(&map)[0];
        let applied = sim.step(&mut s, &cmd).unwrap().applied_torque[0];
        let speed = s.joint_velocities(&map)[0];
        peak = peak.max(speed);
        let (_, hi) = sim.params().motor.torque_range(speed_before);
        assert!(applied <= hi + 1e-9, "torque {applied} within the envelope {hi} at {speed_before} rad/s");
        if s.joint_positions(&map)[0] > 0.7 {
            break;
        }
    }
    assert!(peak > 10.0, "the light hip spins up: {peak} rad/s");
    assert!(peak <= robot::VELOCITY_LIMIT * 1.05, "but not past the no-load speed: {peak} rad/s");
}

/// A board whose targets are where the joint will be at the end of the step applies exactly the
/// feedforward, whatever its gains: a PD command with tau = τ and targets (q⁺, v⁺) of the pure
/// torque step τ reproduces that step (the implicit fold solves the same equation with another
/// diagonal), also where the start-of-step prediction of the PD torque leaves the envelope
/// while the torque at the end of the step does not. Planner rollouts rely on it to follow an
/// iterate with new gains.
#[test]
fn targets_at_the_end_of_the_step_make_the_pd_add_nothing() {
    // "hard": 30 N·m on every motor of a leg in the air, inside the envelope, but the joints
    // accelerate so fast that the PD's start-of-step prediction is far outside it.
    for (label, height, lateral, hard) in
        [("airborne", 5.0, 0.0, false), ("standing", 0.0, 0.0, false), ("sliding", 0.0, 0.3, false), ("airborne, hard", 5.0, 0.0, true)]
    {
        let mut sim = Simulator::a1(SimParams::default()).unwrap();
        let mut s0 = sim.stand_state(&robot::STAND_POSE, height).unwrap();
        let map = *sim.motor_map();
        // Settle the stand a little so that contacts carry load.
        let hold = MotorCommand::pd_hold(&robot::STAND_POSE, [60.0; 3], [2.0; 3]);
        for _ in 0..20 {
            sim.step(&mut s0, &hold).unwrap();
        }
        s0.v[1] += lateral;
        let tau: [f64; 12] = std::array::from_fn(|i| if hard { 30.0 } else { [1.0, -3.0, 8.0][i % 3] + 0.1 * i as f64 });
        let mut a = s0.clone();
        let applied_a = sim.step(&mut a, &MotorCommand::torques(&tau)).unwrap().applied_torque;
        let (q1, v1) = (a.joint_positions(&map), a.joint_velocities(&map));
        let mut cmd = MotorCommand::torques(&tau);
        for (i, m) in cmd.motors.iter_mut().enumerate() {
            (m.q, m.dq, m.kp, m.kd) = (q1[i], v1[i], 0.3 + 1.7 * i as f64, if hard { 3.0 } else { 0.2 * (i % 4) as f64 });
        }
        let mut b = s0.clone();
        let applied_b = sim.step(&mut b, &cmd).unwrap().applied_torque;
        let dv = (a.v.clone() - b.v.clone()).amax();
        let du = applied_a.iter().zip(&applied_b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(dv < 1e-9 && du < 1e-9, "{label}: the PD changed the step: |Δv| {dv:e}, |Δτ| {du:e}");
    }
}
