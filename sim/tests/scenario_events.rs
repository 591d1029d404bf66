//! Scenario inputs do what they say: commands act `input-delay-s` later, a motor block zeroes
//! every torque for its window, a push changes the base velocity by exactly Δv (world frame),
//! and the sensors follow the stack's conventions (accelerometer = specific force: +9.81 along
//! z standing, ≈ 0 in free fall; quaternion (x, y, z, w) of the base).

use sim::{MotorCommand, Scenario, ScenarioRunner};

fn runner(text: &str) -> ScenarioRunner {
    let mut s = Scenario::from_toml(text).unwrap();
    s.noise.enabled = false;
    ScenarioRunner::new(&dynamics::Model::a1().unwrap(), &s).unwrap()
}

#[test]
fn commands_act_after_the_input_delay_and_not_during_a_motor_block() {
    // High in the air: pure torques are applied as commanded (no contact, far from the envelope).
    let mut r = runner("input-delay-s = 0.010\n[initial]\nheight-m = 2.0\n[[motor-block]]\ntime-s = 0.030\nduration-s = 0.005\n");
    for k in 0..40u32 {
        let mut tau = [0.0; 12];
        tau[0] = 0.01 * (k + 1) as f64;
        let blocked = r.tick(&MotorCommand::torques(&tau)).unwrap().blocked;
        let applied = r.last_report().applied_torque[0];
        let expected = if (30..35).contains(&k) { 0.0 } else { 0.01 * (k.saturating_sub(10) + 1) as f64 };
        assert_eq!(blocked, (30..35).contains(&k), "tick {k}");
        assert!((applied - expected).abs() < 1e-12, "tick {k}: applied {applied}, expected {expected}");
    }
}

#[test]
fn a_push_changes_the_base_velocity_by_delta_v_in_the_world_frame() {
    let mut r = runner("[initial]\nheight-m = 2.0\n[[push]]\ntime-s = 0.005\nspeed-mps = 1.5\ndirection = [0.0, 3.0, 4.0]\n");
    let mut before = nalgebra::Vector3::zeros();
    for k in 0..10 {
        let v0 = r.state().base_velocity_world();
        let out = r.tick(&MotorCommand::ZERO).unwrap();
        let pushed = out.fired().any(|e| matches!(e, sim::scenario::FiredEvent::Push { .. }));
        assert_eq!(pushed, k == 5, "tick {k}");
        if k == 5 {
            before = v0;
        }
    }
    // Free fall adds −g·t to z over the 5 ticks after the push; the push itself is (0, 0.9, 1.2).
    let dv = r.state().base_velocity_world() - before;
    let g = 9.81 * 0.005;
    assert!((dv - nalgebra::Vector3::new(0.0, 0.9, 1.2 - g)).norm() < 1e-6, "{dv}");
}

#[test]
fn sensors_follow_the_stack_conventions() {
    let mut r = runner("[initial]\nheight-m = 0.0\n");
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    for _ in 0..1500 {
        r.tick(&hold).unwrap();
    }
    let s = r.last_output().sensors;
    let q = r.state().base_rotation();
    // At rest: Rᵀ·(0, 0, 9.81), i.e. +g along the trunk's z up to its small settled pitch.
    let expected = q.inverse() * nalgebra::Vector3::new(0.0, 0.0, 9.81);
    let a = nalgebra::Vector3::from(s.accelerometer);
    assert!((a - expected).norm() < 1e-3 && a.z > 9.8, "standing: {a} vs {expected}");
    assert!(s.gyroscope.iter().all(|w| w.abs() < 1e-4));
    assert_eq!(s.quaternion_xyzw, [q.i, q.j, q.k, q.w]);
    let weight = 12.777 * 9.81;
    assert!((s.foot_force.iter().sum::<f64>() - weight).abs() < 0.5);
    let mut falling = runner("[initial]\nheight-m = 1.0\n");
    falling.tick(&MotorCommand::ZERO).unwrap();
    let f = falling.tick(&MotorCommand::ZERO).unwrap().sensors.accelerometer;
    assert!(f.iter().all(|a| a.abs() < 1e-6), "free fall reads zero specific force: {f:?}");
}
