//! `gait-start-s` (issue 18, a planner swapped in while walking): the baselines' gait clock
//! pinned to robot time. Without it each planner starts its gait at the first estimate it
//! answers, so one started mid-walk stands first, with two feet in the air, and then trots out of
//! phase with the robot. In-process (ground truth as the estimate, the controller's command
//! straight to the simulator, as `faithful.rs`' first run), so these are about the planners'
//! logic; `launch/tests/live_swap.rs` swaps the processes.

#[path = "../examples/faithful/core.rs"]
#[allow(dead_code)]
mod faithful_core;

use baselines::{BaselinePlanner, PlannerConfig};
use centroidal::gait::Gait;
use centroidal::PlannerKind;
use dynamics::chart::SdkChart;
use msgs::EstimatedState;
use sim::{SimParams, SimState, Simulator};

fn walk(gait_start_s: Option<f64>) -> PlannerConfig {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/walk.toml"));
    let cfg: PlannerConfig = msgs::process::load_config(Some(path), false).unwrap();
    PlannerConfig { gait_start_s, ..cfg }
}

/// The in-process trot with a fresh planner of each `(from robot time s, kind)` taking over at its
/// time (the first at 0), until `until_s`. Returns whether it fell, the base position's forward
/// coordinate at every tick, and the planner running at the end with the estimate of its last tick.
fn trot(planners: &[(f64, PlannerKind)], cfg: &PlannerConfig, until_s: f64) -> (bool, Vec<f64>, BaselinePlanner, EstimatedState) {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let chart = SdkChart::new(sim.motor_map());
    let mut s: SimState = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let ground = sim.params().contact.ground_height;
    let ticks = (until_s * 1e3).round() as u64;
    let mut next = 0;
    let mut planner = None;
    let (mut fell, mut x) = (false, Vec::new());
    let mut est = EstimatedState::default();
    for k in 0..ticks {
        if next < planners.len() && k as f64 * 1e-3 >= planners[next].0 - 1e-9 {
            planner = Some(BaselinePlanner::new(planners[next].1, cfg).unwrap());
            next += 1;
        }
        let p = planner.as_mut().unwrap();
        est = faithful_core::estimate_of(&chart, &s, k * 1_000_000, k + 1);
        let cmd = p.step(&est).unwrap();
        sim.step(&mut s, &faithful_core::to_sim_in_process(&cmd)).unwrap();
        let (b, r) = (s.base_position(), s.base_rotation());
        fell |= robot::fall::fell(&[b.x, b.y, b.z], &[r.i, r.j, r.k, r.w], ground);
        x.push(b.x);
    }
    (fell, x, planner.unwrap(), est)
}

/// Mean forward speed between robot times a and b (s) of a run's forward positions.
fn speed(x: &[f64], a: f64, b: f64) -> f64 {
    let (i, j) = ((a * 1e3) as usize, (b * 1e3) as usize - 1);
    (x[j] - x[i]) / ((j - i) as f64 * 1e-3)
}

#[test]
fn a_planner_first_asked_at_2_s_with_gait_start_0_is_in_the_trot_at_2_s() {
    let (_, _, walking, est) = trot(&[(0.0, PlannerKind::ConvexMpc)], &walk(Some(0.0)), 2.0);
    let t = est.robot_time_ns as f64 * 1e-9;
    let schedule = Gait::new(walk(None).settings(PlannerKind::ConvexMpc).unwrap().gait);
    let trot_mask = schedule.stance_mask(t);
    assert_eq!(trot_mask.count_ones(), 2, "the trot has two feet in the air at {t} s");
    assert_eq!(walking.loco.stance, trot_mask);
    for kind in [PlannerKind::ConvexMpc, PlannerKind::InstantQp] {
        // Pinned: its gait's time at its first estimate is the robot time, in the walking one's phase.
        let mut pinned = BaselinePlanner::new(kind, &walk(Some(0.0))).unwrap();
        pinned.step(&est).unwrap();
        assert!((pinned.controller_time_s(est.robot_time_ns) - t).abs() < 1e-12);
        assert_eq!(pinned.loco.stance, trot_mask, "{kind:?} pinned: the trot's stance set at {t} s");
        assert!(pinned.loco.gait.speed(pinned.controller_time_s(est.robot_time_ns)) > 0.19, "{kind:?}: walking speed commanded");
        // Not pinned (today's default): its gait starts here, standing on all four feet.
        let mut fresh = BaselinePlanner::new(kind, &walk(None)).unwrap();
        fresh.step(&est).unwrap();
        assert_eq!(fresh.controller_time_s(est.robot_time_ns), 0.0);
        assert_eq!(fresh.loco.stance, 0b1111, "{kind:?} not pinned: the standing phase");
    }
}

#[test]
fn pinned_planners_started_at_different_times_agree_on_the_phase() {
    let cfg = walk(Some(0.0));
    let mut a = BaselinePlanner::new(PlannerKind::ConvexMpc, &cfg).unwrap();
    let mut b = BaselinePlanner::new(PlannerKind::ConvexMpc, &cfg).unwrap();
    let (_, _, _, mut est) = trot(&[(0.0, PlannerKind::ConvexMpc)], &cfg, 0.01);
    // The same estimate at later robot times (the phase is a function of time alone).
    let (mut same, mut differ) = (0, 0);
    for k in 0..400u64 {
        est.robot_time_ns = 2_000_000_000 + k * 1_000_000;
        est.header.seq += 1;
        a.step(&est).unwrap();
        if k >= 137 {
            b.step(&est).unwrap();
            if a.loco.stance == b.loco.stance {
                same += 1;
            } else {
                differ += 1;
            }
            assert_eq!(a.controller_time_s(est.robot_time_ns), b.controller_time_s(est.robot_time_ns));
        }
    }
    assert_eq!((same, differ), (263, 0));
}

/// The swap itself, in-process: Convex MPC to 2.0 s, Instant QP to 3.0 s, Convex MPC again to
/// 5.0 s, each planner a fresh one. Pinned, the robot trots on at the commanded 0.2 m/s; not
/// pinned, each new planner stops the walk (stand 0.5 s with two feet in the air, ramp up again
/// for 1 s), which costs speed. Measured (2026-12-24, dev profile): pinned 0.199 m/s over
/// [2, 5] s (one planner throughout: 0.200), not pinned 0.078 m/s.
#[test]
fn a_planner_swapped_in_mid_trot_keeps_the_walk_going_only_when_pinned() {
    let swaps = [(0.0, PlannerKind::ConvexMpc), (2.0, PlannerKind::InstantQp), (3.0, PlannerKind::ConvexMpc)];
    let (fell, x, _, _) = trot(&swaps, &walk(Some(0.0)), 5.0);
    let (fell_one, x_one, _, _) = trot(&swaps[..1], &walk(Some(0.0)), 5.0);
    let (fell_free, x_free, _, _) = trot(&swaps, &walk(None), 5.0);
    let (v, v_one, v_free) = (speed(&x, 2.0, 5.0), speed(&x_one, 2.0, 5.0), speed(&x_free, 2.0, 5.0));
    eprintln!("pinned: fell {fell}, {v:.4} m/s; one planner: fell {fell_one}, {v_one:.4} m/s; not pinned: fell {fell_free}, {v_free:.4} m/s");
    assert!(!fell && !fell_one, "pinned swaps must not fall");
    assert!((v - 0.2).abs() < 0.02, "pinned: {v} m/s over the swaps, commanded 0.2");
    assert!((v - v_one).abs() < 0.02, "pinned: {v} m/s, one planner throughout {v_one}");
    assert!(fell_free || v_free < 0.15, "not pinned, the swaps must cost the walk: {v_free} m/s");
}
