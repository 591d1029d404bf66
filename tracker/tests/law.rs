//! The tracking law on a synthetic plan with a transition: which reference it follows on a late,
//! an early and an unmatched contact mode (paper III-D), and manifold interpolation within a
//! segment. Each reference carries a marker in its base x so the tracking error reveals it.

use msgs::{EstimatedState, Trajectory};
use tracker::{Following, StandConfig, StandPlanner};

mod common;
use common::{estimate, law};

const DT: f64 = 0.02;

fn plan() -> Box<Trajectory> {
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().canonical().clone();
    let mut t = Trajectory::new_boxed();
    t.trajectory_id = 7;
    t.t0_robot_ns = 1_000_000_000;
    t.knot_dt = DT;
    t.knot_count = 10;
    for k in 0..10 {
        let kn = &mut t.knots[k];
        kn.q = stand.q;
        kn.q[0] = 0.001 * k as f64; // marker: knot k sits at x = k mm
        kn.u = stand.u;
        kn.k.copy_from_slice(&stand.k);
        kn.contact_mask = if k <= 4 { 0b1111 } else { 0b1110 };
    }
    t.transition_count = 1;
    let tr = &mut t.transitions[0];
    tr.knot_index = 4;
    tr.mask_before = 0b1111;
    tr.mask_after = 0b1110;
    tr.time_s = 0.095;
    for e in 0..5 {
        let mut x = [0.0; 37];
        x[..19].copy_from_slice(&stand.q);
        x[0] = 0.100 + 0.001 * e as f64; // forward-extension marker
        tr.forward_extension[e] = x;
        x[0] = 0.200 + 0.001 * e as f64; // backward-extension marker
        tr.backward_extension[e] = x;
    }
    t
}

#[test]
fn matching_mode_follows_the_knot_interpolated_within_its_segment() {
    let p = plan();
    let mut law = law();
    let o = law.track(&p, &estimate(0.01, 0b1111, &p.knots[0].q)).unwrap();
    assert_eq!((o.knot, o.following), (Some(0), Following::Nominal));
    // Halfway between knot 0 (x = 0) and knot 1 (x = 1 mm): reference x = 0.5 mm, estimate x = 0.
    assert!((o.error[0] + 0.0005).abs() < 1e-9, "{}", o.error[0]);
    // Across the transition knot there is no interpolation: knot 4 is held.
    let o = law.track(&p, &estimate(0.09, 0b1111, &p.knots[0].q)).unwrap();
    assert!((o.error[0] + 0.004).abs() < 1e-9, "{}", o.error[0]);
}

#[test]
fn a_late_event_follows_the_forward_extension() {
    let p = plan();
    let mut law = law();
    // At 0.12 s the plan has lifted leg 0 (knot 6, mask 1110); the robot still stands on four.
    let o = law.track(&p, &estimate(0.12, 0b1111, &p.knots[0].q)).unwrap();
    assert_eq!(o.following, Following::ForwardExtension);
    // 25 ms after the event: extension sample floor(0.025 / 0.02) = 1, marker 0.101.
    assert!((o.error[0] + 0.101).abs() < 1e-9, "{}", o.error[0]);
}

#[test]
fn an_early_event_follows_the_backward_extension() {
    let p = plan();
    let mut law = law();
    // At 0.07 s the plan still stands on four (knot 3); the robot has already lifted leg 0.
    let o = law.track(&p, &estimate(0.07, 0b1110, &p.knots[0].q)).unwrap();
    assert_eq!(o.following, Following::BackwardExtension);
    // 25 ms before the event: sample 1, marker 0.201.
    assert!((o.error[0] + 0.201).abs() < 1e-9, "{}", o.error[0]);
}

#[test]
fn an_unmatched_mode_holds_the_last_matching_knot_and_the_plan_expires() {
    let p = plan();
    let mut law = law();
    let _ = law.track(&p, &estimate(0.045, 0b1111, &p.knots[0].q)).unwrap(); // knot 2 matches
                                                                             // A flicker shorter than the hold delay keeps following the plan's knot ...
    let o = law.track(&p, &estimate(0.05, 0b0011, &p.knots[0].q)).unwrap();
    assert_eq!(o.following, Following::Nominal);
    // ... a mismatch that lasts holds the last matching knot.
    let o = law.track(&p, &estimate(0.071, 0b0011, &p.knots[0].q)).unwrap();
    assert_eq!(o.following, Following::LastMatching);
    assert!((o.error[0] + 0.002).abs() < 1e-9, "holds knot 2: {}", o.error[0]);
    assert!(law.track(&p, &estimate(0.25, 0b1110, &p.knots[0].q)).is_none(), "past the last knot");
    let mut before = estimate(0.0, 0b1111, &p.knots[0].q);
    before.robot_time_ns = 999_000_000;
    assert!(law.track(&p, &before).is_none(), "before the first knot");
}

#[test]
fn the_sway_plan_keeps_the_feet_in_place_and_is_a_valid_trajectory() {
    use msgs::Validate;
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().anchored(0.3, -0.2, 0.4);
    let mut sway = tracker::sway::SwayPlanner::new(stand.clone()).unwrap();
    let j = sway.joints_for(0.02);
    assert!(j.iter().zip(&stand.q[7..]).any(|(a, b)| (a - b).abs() > 1e-3), "joints must move");
    let mut t = Trajectory::new_boxed();
    sway.fill(&mut t, 5_000_000_000, 4_000_000_000, 0.02, 2.0, 64, 0.02, 1);
    t.header.schema_version = msgs::SCHEMA_VERSION;
    assert_eq!(t.validate(), Ok(()));
    // Feet stay put: forward kinematics at two knots put every foot at the same place.
    let model = dynamics::Model::a1().unwrap();
    let mut data = dynamics::Data::new(&model);
    let map = dynamics::MotorMap::new(&model).unwrap();
    let chart = tracker::chart::Chart::new(&model, map);
    let mut feet = Vec::new();
    for k in [0, 25] {
        let mut q = nalgebra::DVector::zeros(model.nq);
        chart.q_to_model(&t.knots[k].q, &mut q);
        feet.push(dynamics::foot_positions(&model, &mut data, &q).unwrap().to_vec());
    }
    assert!((t.knots[0].q[1] - t.knots[25].q[1]).abs() > 1e-3, "the base moves");
    for leg in 0..4 {
        assert!((feet[0][leg] - feet[1][leg]).norm() < 1e-6, "foot {leg} moved");
    }
}

#[test]
fn a_plan_made_of_the_stand_reference_commands_exactly_what_the_stand_does() {
    let sp = StandPlanner::new(&StandConfig::default()).unwrap();
    let stand = sp.anchored(0.0, 0.0, 0.0);
    let mut sway = tracker::sway::SwayPlanner::new(stand.clone()).unwrap();
    let mut t = Trajectory::new_boxed();
    // Zero amplitude: every knot is the stand reference.
    sway.fill(&mut t, 1_000_000_000, 1_000_000_000, 0.0, 2.0, 64, 0.02, 1);
    let mut q = stand.q;
    q[1] += 0.01; // the robot is 1 cm off to the left
    q[8] += 0.05;
    let e = estimate(0.013, 0b1111, &q);
    let mut law = law();
    let a = law.track(&t, &e).unwrap();
    let b = law.stand(&stand, &e);
    for i in 0..12 {
        assert!((a.motors[i].tau - b.motors[i].tau).abs() < 1e-9, "motor {i}: {} vs {}", a.motors[i].tau, b.motors[i].tau);
        assert_eq!(a.motors[i].q, b.motors[i].q);
    }
}

#[test]
fn on_a_sway_plan_a_robot_exactly_on_the_reference_has_zero_tracking_error() {
    let sp = StandPlanner::new(&StandConfig::default()).unwrap();
    let stand = sp.anchored(0.0, 0.0, 0.0);
    let mut sway = tracker::sway::SwayPlanner::new(stand.clone()).unwrap();
    let mut t = Trajectory::new_boxed();
    sway.fill(&mut t, 1_000_000_000, 1_000_000_000, 0.02, 4.0, 64, 0.02, 1);
    let mut law = law();
    for k in [0usize, 5, 30] {
        let kn = &t.knots[k];
        let mut e = EstimatedState::default();
        e.robot_time_ns = 1_000_000_000 + (k as u64) * 20_000_000;
        e.contact_mask = 0b1111;
        e.set_from_qv(&kn.q, &kn.v);
        let o = law.track(&t, &e).unwrap();
        let err: f64 = o.error.iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(err < 1e-9, "knot {k}: max |x ⊖ x_ref| = {err}, {:?}", &o.error[..8]);
    }
}

/// The boards evaluate their PD after the 1 ms step, when the joints have moved along the plan:
/// their targets are the reference one tick ahead, so that a robot on the plan gets exactly the
/// planned torque (what the planner's rollouts assume). Targets at the sample's reference would
/// oppose the planned motion by kp·h·v + kd·Δv.
#[test]
fn the_boards_targets_are_the_reference_one_tick_ahead() {
    let sp = StandConfig::default();
    let stand = StandPlanner::new(&sp).unwrap().anchored(0.0, 0.0, 0.0);
    let mut sway = tracker::sway::SwayPlanner::new(stand).unwrap();
    let mut t = Trajectory::new_boxed();
    sway.fill(&mut t, 1_000_000_000, 1_000_000_000, 0.02, 1.0, 64, 0.02, 1);
    let at = |t_rel: f64| {
        let kn = &t.knots[3];
        let mut e = EstimatedState::default();
        e.robot_time_ns = 1_000_000_000 + (t_rel * 1e9).round() as u64;
        e.contact_mask = 0b1111;
        e.set_from_qv(&kn.q, &kn.v);
        e
    };
    let mut ahead = law();
    let mut now = law().with_board_lookahead(0.0);
    let (t_rel, h) = (0.065, tracker::law::DEFAULT_BOARD_LOOKAHEAD_S);
    let a = ahead.track(&t, &at(t_rel)).unwrap();
    let b = now.track(&t, &at(t_rel + h)).unwrap();
    let c = now.track(&t, &at(t_rel)).unwrap();
    let mut moved: f64 = 0.0;
    for i in 0..12 {
        assert!(
            (a.motors[i].q - b.motors[i].q).abs() < 1e-12 && (a.motors[i].dq - b.motors[i].dq).abs() < 1e-12,
            "motor {i}: target not the reference at t + h"
        );
        assert!((a.motors[i].tau - c.motors[i].tau).abs() < 1e-12, "motor {i}: the feedforward is the law at the sample");
        moved = moved.max((a.motors[i].q - c.motors[i].q).abs());
    }
    assert!(moved > 1e-6, "the plan moves within a tick ({moved} rad), so the test can tell");
}
