//! Every shipped scenario parses and plays to its end in-process, firing its events at their
//! robot times; the stand scenario succeeds under a PD stand.

use std::time::Instant;

use msgs::LowCmd;
use sim::scenario::FiredEvent;
use sim_bridge::bridge::Bridge;
use sim_bridge::config::BridgeConfig;

fn stand_cmd() -> LowCmd {
    let mut c = LowCmd::default();
    for (i, m) in c.motors.iter_mut().enumerate() {
        m.q = robot::STAND_POSE[i];
        m.kp = robot::STANCE_KP[i % 3];
        m.kd = robot::STANCE_KD[i % 3];
        m.motor_mode = robot::wire::MODE_SERVO;
    }
    c
}

fn play(name: &str) -> (Vec<(u64, FiredEvent)>, Option<bool>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name);
    let scenario = sim_bridge::load_scenario(&path).unwrap();
    let mut bridge = Bridge::new(&BridgeConfig::default(), &scenario).unwrap();
    let mut events = Vec::new();
    let cmd = stand_cmd();
    while bridge.ended().is_none() {
        bridge.offer(&cmd, Instant::now()).unwrap();
        bridge.tick(false).unwrap();
        events.extend(bridge.events());
    }
    (events, bridge.ended())
}

#[test]
fn shipped_scenarios_play_to_the_end_with_their_events_on_time() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["motor_block_150ms.toml", "push_lateral_0p5.toml", "push_lateral_1p0.toml", "push_lateral_1p5.toml", "stand.toml", "walk_10s.toml"]);

    let (events, success) = play("stand.toml");
    assert_eq!(events.first(), Some(&(1_000_000, FiredEvent::Start)));
    assert_eq!(events.last(), Some(&(10_000_000_000, FiredEvent::End { success: true })));
    assert_eq!(success, Some(true));

    for (file, speed) in [("push_lateral_0p5.toml", 0.5), ("push_lateral_1p0.toml", 1.0), ("push_lateral_1p5.toml", 1.5)] {
        let (events, _) = play(file);
        assert!(events.contains(&(2_001_000_000, FiredEvent::Push { delta_v: [0.0, speed, 0.0] })), "{file}: {events:?}");
        assert!(matches!(events.last(), Some(&(6_000_000_000, FiredEvent::End { .. }))), "{file}");
    }
    // The walk's gait is the planner's: the scenario only runs the plant 10 s, unperturbed.
    let (events, _) = play("walk_10s.toml");
    assert!(!events.iter().any(|(_, e)| matches!(e, FiredEvent::Push { .. } | FiredEvent::MotorBlock { .. })), "{events:?}");
    assert!(matches!(events.last(), Some(&(10_000_000_000, FiredEvent::End { .. }))));
    let (events, _) = play("motor_block_150ms.toml");
    assert!(events.contains(&(2_001_000_000, FiredEvent::MotorBlock { duration_s: 0.15 })), "{events:?}");
}
