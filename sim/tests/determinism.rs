//! Two runs of one scenario — with sensor noise, a randomised plant, input delay, a push and a
//! motor block — give bit-identical logs, and a different seed gives a different one (so the
//! noise really is drawn, from the scenario's seed and nothing else).

use sim::{MotorCommand, Scenario, ScenarioRunner};

const SCENARIO: &str = r#"
name = "determinism"
duration-s = 0.8
seed = 11
input-delay-s = 0.01
[noise]
enabled = true
[randomize]
mass-scale = 0.1
friction = [0.5, 1.0]
[[push]]
time-s = 0.2
speed-mps = 1.0
[[motor-block]]
time-s = 0.5
duration-s = 0.15
"#;

fn log_of(scenario: &Scenario) -> (Vec<u64>, usize) {
    let model = dynamics::Model::a1().unwrap();
    let mut runner = ScenarioRunner::new(&model, scenario).unwrap();
    let mut log = Vec::new();
    let mut events = 0;
    let mut q = [0.0; 12];
    let mut dq = [0.0; 12];
    while runner.ended().is_none() {
        // A closed loop on the noisy sensors of the previous tick, so noise feeds back into the state.
        let mut cmd = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
        for i in 0..12 {
            cmd.motors[i].tau = -0.5 * (q[i] - robot::STAND_POSE[i]) - 0.01 * dq[i];
        }
        let out = runner.tick(&cmd).unwrap();
        events += out.event_count;
        let s = out.sensors;
        q = s.joint_q;
        dq = s.joint_dq;
        let st = runner.state();
        for x in s.joint_q.iter().chain(&s.joint_dq).chain(&s.accelerometer).chain(&s.gyroscope).chain(&s.foot_force).chain(&s.quaternion_xyzw) {
            log.push(x.to_bits());
        }
        log.extend(st.q.iter().chain(st.v.iter()).map(|x| x.to_bits()));
    }
    (log, events)
}

#[test]
fn two_runs_of_one_scenario_give_bit_identical_logs() {
    let scenario = Scenario::from_toml(SCENARIO).unwrap();
    let (a, events) = log_of(&scenario);
    let (b, _) = log_of(&scenario);
    assert_eq!(a.len(), b.len());
    assert!(a == b, "first difference at {}", a.iter().zip(&b).position(|(x, y)| x != y).unwrap());
    // Start, push, motor block, end.
    assert_eq!(events, 4);
    let mut other = scenario.clone();
    other.seed = 12;
    let (c, _) = log_of(&other);
    assert!(a != c, "another seed must change the noise and the plant");
}
