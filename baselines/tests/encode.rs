//! The encoding of one controller tick as knots (`baselines::encode`), checked on real states of
//! a trot: the plan's law u + K·(x ⊖ x_k) (evaluated here with the chart, not the tracker) gives
//! the controller's torque at the estimate, the gains are the documented joint PD and nothing
//! else, and the plan's header says what the tracker needs (follow by time, final, no records).

#[path = "../examples/faithful/core.rs"]
#[allow(dead_code)]
mod faithful_core;

use baselines::planner::SolveTiming;
use baselines::{BaselinePlanner, PlannerConfig};
use centroidal::legs::LegTask;
use centroidal::{Command, PlannerKind};
use dynamics::chart::SdkChart;
use msgs::{EstimatedState, Knot, Trajectory};
use robot::{NDX, NUM_LEGS, NUM_MOTORS, NV};
use sim::{SimParams, Simulator};

/// The plan's law at `est` for knot `kn`, motor by motor (what the tracker computes without its
/// interpolation and clamps).
fn law(chart: &SdkChart, kn: &Knot, est: &EstimatedState) -> [f64; NUM_MOTORS] {
    let (q, v) = est.to_qv();
    let dx = chart.state_difference(&kn.q, &kn.v, &q, &v).unwrap();
    std::array::from_fn(|i| kn.u[i] + (0..NDX).map(|j| kn.gain(i, j) * dx[j]).sum::<f64>())
}

/// The torque the in-process command gives at the estimate's joints (the boards' law).
fn board(cmd: &Command, est: &EstimatedState) -> [f64; NUM_MOTORS] {
    std::array::from_fn(|i| cmd.tau[i] + cmd.kp[i] * (cmd.q[i] - est.joint_q[i]) + cmd.kd[i] * (cmd.dq[i] - est.joint_dq[i]))
}

/// Runs the in-process trot for `ticks` and returns the planner, the last estimate, its command
/// and the plan answering it.
fn trot_until(kind: PlannerKind, ticks: u64) -> (BaselinePlanner, EstimatedState, Command, Box<Trajectory>, SdkChart) {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let chart = SdkChart::new(sim.motor_map());
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let mut p = BaselinePlanner::new(kind, &PlannerConfig::default()).unwrap();
    let mut plan = Trajectory::new_boxed();
    for k in 0..ticks {
        let est = faithful_core::estimate_of(&chart, &s, k * 1_000_000, k + 1);
        let cmd = p.step(&est).unwrap();
        if k + 1 == ticks {
            p.fill(&mut plan, &est, &cmd, SolveTiming { start_ns: 7, duration_ns: 3 });
            return (p, est, cmd, plan, chart);
        }
        sim.step(&mut s, &faithful_core::to_sim_in_process(&cmd)).unwrap();
    }
    unreachable!("ticks > 0")
}

/// 0.65 s: the first trot half-cycle, FL and RR in swing (offsets ½ in a 0.4 s, 50 % duty trot
/// that starts at 0.5 s), FR and RL in stance.
const MID_SWING: u64 = 650;

#[test]
fn knot_0_is_the_controller_command_at_the_estimate() {
    for kind in [PlannerKind::ConvexMpc, PlannerKind::InstantQp] {
        let (p, est, cmd, plan, chart) = trot_until(kind, MID_SWING);
        assert_eq!(p.loco.stance, 0b1001, "{kind:?}: FR and RL in stance at 0.65 s");
        let want = board(&cmd, &est);
        let got = law(&chart, &plan.knots()[0], &est);
        for i in 0..NUM_MOTORS {
            assert!((got[i] - want[i]).abs() < 1e-9, "{kind:?} motor {i}: plan {} vs controller {}", got[i], want[i]);
        }
        // Not a trivial agreement: the swing legs' torques come through a non-zero PD.
        assert!(want.iter().any(|t| t.abs() > 1.0));
    }
}

#[test]
fn gains_are_joint_pd_on_swing_legs_and_damping_on_stance_legs() {
    let (p, _est, cmd, plan, _) = trot_until(PlannerKind::ConvexMpc, MID_SWING);
    for (k, kn) in plan.knots().iter().enumerate() {
        for i in 0..NUM_MOTORS {
            let leg = i / 3;
            let (kq, kv) = (kn.gain(i, 6 + i), kn.gain(i, NV + 6 + i));
            for j in 0..NDX {
                if j != 6 + i && j != NV + 6 + i {
                    assert_eq!(kn.gain(i, j), 0.0, "knot {k}: K[{i},{j}] off the joint diagonal");
                }
            }
            match p.loco.tasks[leg] {
                LegTask::Force(_) => {
                    assert_eq!(kq, 0.0, "knot {k} motor {i}: no position gain on a stance leg");
                    assert_eq!(kv, -cmd.kd[i], "knot {k} motor {i}: the boards' joint damping only");
                }
                LegTask::Track { .. } => {
                    // The Cartesian swing stiffness seen by the joint, JᵀKpJ's diagonal: positive
                    // for every joint of a bent leg (400 N/m × lever² of a few cm).
                    assert!(kq < -0.1, "knot {k} motor {i}: swing position gain {kq}");
                    assert!(kv < -cmd.kd[i], "knot {k} motor {i}: swing damping {kv} adds to the boards'");
                }
            }
        }
    }
    assert!(matches!(p.loco.tasks[1], LegTask::Track { .. }) && matches!(p.loco.tasks[0], LegTask::Force(_)));
}

#[test]
fn knots_carry_the_stance_set_and_the_forces_and_the_header_follows_by_time() {
    let (p, est, _cmd, plan, _) = trot_until(PlannerKind::InstantQp, MID_SWING);
    let cfg = PlannerConfig::default();
    assert_eq!(plan.knots().len(), cfg.knots);
    assert_eq!(plan.transitions().len(), 0, "no transition records: the tracker follows by time");
    assert_eq!(plan.final_plan, 1);
    assert_eq!(plan.t0_robot_ns, est.robot_time_ns);
    assert_eq!(plan.estimated_state_seq, est.header.seq);
    assert_eq!((plan.solve_start_ns, plan.solve_duration_ns), (7, 3));
    assert!((plan.knot_dt - cfg.knot_dt_ms * 1e-3).abs() < 1e-15);
    let (q, v) = est.to_qv();
    for kn in plan.knots() {
        assert_eq!(kn.contact_mask, p.loco.stance);
        assert_eq!(&kn.q[..7], &q[..7], "the base is the estimate's");
        assert_eq!(&kn.v[..6], &v[..6]);
        for l in 0..NUM_LEGS {
            let want: [f64; 3] = if p.loco.stance >> l & 1 == 1 { p.loco.forces[l].into() } else { [0.0; 3] };
            assert_eq!(kn.grf[l], want, "leg {l}");
        }
    }
    // Stance support: the planned vertical forces carry the body (~12.5 kg) within the QP's
    // acceleration; swing legs carry nothing.
    let fz: f64 = plan.knots()[0].grf.iter().map(|f| f[2]).sum();
    assert!(fz > 60.0 && fz < 250.0, "Σfz = {fz}");
}

#[test]
fn later_swing_knots_move_the_joint_target_along_the_foot_velocity() {
    let (p, _est, _cmd, plan, _) = trot_until(PlannerKind::ConvexMpc, MID_SWING);
    let LegTask::Track { v: v_target, .. } = p.loco.tasks[1] else { panic!("FL swings at 0.65 s") };
    // Joint targets of consecutive knots differ by J⁺·v*·Δt: the same step every knot, and
    // zero only if the foot target stands still.
    let step = |k: usize| -> [f64; 3] { std::array::from_fn(|a| plan.knots()[k + 1].q[7 + 3 + a] - plan.knots()[k].q[7 + 3 + a]) };
    let s0 = step(0);
    let s5 = step(5);
    for a in 0..3 {
        assert!((s0[a] - s5[a]).abs() < 1e-12, "a constant step: {s0:?} vs {s5:?}");
    }
    assert!(v_target.norm() > 0.05, "FL's foot target moves mid-swing: {v_target}");
    assert!(s0.iter().map(|x| x.abs()).sum::<f64>() > 1e-5, "joint targets advance: {s0:?}");
}

#[test]
fn the_stand_fallback_is_its_own_pd_on_the_stand_pose() {
    let mut p = BaselinePlanner::new(PlannerKind::InstantQp, &PlannerConfig::default()).unwrap();
    let mut est = EstimatedState::default();
    est.robot_time_ns = 1_000_000;
    est.joint_q = robot::STAND_POSE;
    let cmd = Command::stand();
    let mut plan = Trajectory::new_boxed();
    p.fill(&mut plan, &est, &cmd, SolveTiming::default());
    for kn in plan.knots() {
        assert_eq!(kn.contact_mask, 0b1111);
        for i in 0..NUM_MOTORS {
            assert_eq!(kn.q[7 + i], robot::STAND_POSE[i]);
            assert_eq!(kn.gain(i, 6 + i), -robot::STANCE_KP[i % 3]);
            assert_eq!(kn.gain(i, NV + 6 + i), -robot::STANCE_KD[i % 3]);
            assert_eq!(kn.u[i], 0.0);
        }
    }
}

#[test]
fn bad_estimates_get_no_plan_and_do_not_panic() {
    let mut p = BaselinePlanner::new(PlannerKind::ConvexMpc, &PlannerConfig::default()).unwrap();
    let mut est = EstimatedState::default();
    est.joint_q = robot::STAND_POSE;
    est.base_position[2] = 0.3;
    est.robot_time_ns = 5_000_000;
    assert!(p.step(&est).is_ok());
    assert_eq!(p.step(&est).err(), Some(baselines::planner::Skip::NotNewer));
    est.robot_time_ns += 1_000_000;
    est.joint_dq[3] = f64::NAN;
    assert_eq!(p.step(&est).err(), Some(baselines::planner::Skip::NonFinite));
    est.joint_dq[3] = 0.0;
    est.health_flags |= msgs::HEALTH_STALE_INPUT;
    assert_eq!(p.step(&est).err(), Some(baselines::planner::Skip::Stale));
    // Time going backwards restarts the controller from standing.
    est.health_flags = 0;
    est.robot_time_ns = 1_000_000;
    assert!(p.step(&est).is_ok());
    assert_eq!(p.restarts, 1);
    assert_eq!(p.controller_time_s(est.robot_time_ns), 0.0);
}

#[test]
fn settings_out_of_range_are_errors() {
    let mut c = PlannerConfig::default();
    c.knots = 0;
    assert!(BaselinePlanner::new(PlannerKind::ConvexMpc, &c).is_err());
    let mut c = PlannerConfig::default();
    c.gait.duty = f64::NAN;
    assert!(BaselinePlanner::new(PlannerKind::ConvexMpc, &c).is_err());
    let mut c = PlannerConfig::default();
    c.knot_dt_ms = 0.0;
    assert!(BaselinePlanner::new(PlannerKind::InstantQp, &c).is_err());
}
