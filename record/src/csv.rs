//! CSV export, one file per topic: a header row, then one row per sample.
//!
//! Time columns: `stamp_s` is the header's CLOCK_MONOTONIC stamp relative to the recording's first
//! message; `robot_time_s` the robot clock where the topic has one.

use std::fmt::Write as _;

use msgs::{EstimatedState, GroundTruth, LoopStats, LowCmd, LowState, OperatorCommand, ScenarioEvent, Trajectory};
use robot::{MOTOR_NAMES, NUM_LEGS};

use crate::kind::TopicKind;
use crate::reader::Recording;

fn push_all(row: &mut String, values: &[f64]) {
    for v in values {
        let _ = write!(row, ",{v}");
    }
}

fn motor_cols(out: &mut String, fields: &[&str]) {
    for name in MOTOR_NAMES {
        for f in fields {
            let _ = write!(out, ",{}_{f}", name.trim_end_matches("_joint"));
        }
    }
}

fn estimate_header(out: &mut String) {
    out.push_str("stamp_s,seq,robot_time_s,px,py,pz,qx,qy,qz,qw,vx_world,vy_world,vz_world,wx_body,wy_body,wz_body");
    for n in MOTOR_NAMES {
        let _ = write!(out, ",{}_q", n.trim_end_matches("_joint"));
    }
    for n in MOTOR_NAMES {
        let _ = write!(out, ",{}_dq", n.trim_end_matches("_joint"));
    }
    for l in robot::Leg::ALL {
        let _ = write!(out, ",{0}_contact,{0}_probability,{0}_foot_x,{0}_foot_y,{0}_foot_z", l.prefix());
    }
    out.push_str(",health_flags\n");
}

fn estimate_row(out: &mut String, t: f64, s: &EstimatedState) {
    let _ = write!(out, "{t},{},{}", s.header.seq, s.robot_time_ns as f64 * 1e-9);
    push_all(out, &s.base_position);
    push_all(out, &s.base_orientation_xyzw);
    push_all(out, &s.base_linear_velocity_world);
    push_all(out, &s.base_angular_velocity_body);
    push_all(out, &s.joint_q);
    push_all(out, &s.joint_dq);
    for leg in 0..NUM_LEGS {
        let _ = write!(out, ",{}", (s.contact_mask >> leg) & 1);
        push_all(out, &[s.contact_probability[leg]]);
        push_all(out, &s.foot_position_world[leg]);
    }
    let _ = writeln!(out, ",{}", s.health_flags);
}

/// The CSV text of one topic of a recording (`None` if the topic has no samples).
pub fn topic_csv(rec: &Recording, kind: TopicKind) -> Option<String> {
    let t0 = rec.messages.first()?.log_time;
    let rel = |ns: u64| ns.saturating_sub(t0) as f64 * 1e-9;
    let mut out = String::new();
    let mut any = false;
    match kind {
        TopicKind::LowState => {
            out.push_str("stamp_s,seq,robot_time_s,source");
            motor_cols(&mut out, &["q", "dq", "ddq", "tau_est", "temperature", "mode"]);
            out.push_str(",imu_qx,imu_qy,imu_qz,imu_qw,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,force_FR,force_FL,force_RR,force_RL\n");
            for s in rec.decode::<LowState>(kind) {
                any = true;
                let _ = write!(out, "{},{},{},{}", rel(s.header.stamp_ns), s.header.seq, s.robot_time_ns as f64 * 1e-9, s.source);
                for m in &s.motors {
                    push_all(&mut out, &[m.q, m.dq, m.ddq, m.tau_est, m.temperature as f64, m.motor_mode as f64]);
                }
                push_all(&mut out, &s.imu.quaternion_xyzw);
                push_all(&mut out, &s.imu.gyroscope);
                push_all(&mut out, &s.imu.accelerometer);
                push_all(&mut out, &s.foot_force);
                out.push('\n');
            }
        }
        TopicKind::LowCmd => {
            out.push_str("stamp_s,seq,estimated_state_seq,robot_time_s,trajectory_id");
            motor_cols(&mut out, &["mode", "q", "dq", "tau", "kp", "kd"]);
            out.push('\n');
            for c in rec.decode::<LowCmd>(kind) {
                any = true;
                let _ = write!(out, "{},{},{},{},{}", rel(c.header.stamp_ns), c.header.seq, c.estimated_state_seq, c.robot_time_ns as f64 * 1e-9, c.trajectory_id);
                for m in &c.motors {
                    push_all(&mut out, &[m.motor_mode as f64, m.q, m.dq, m.tau, m.kp, m.kd]);
                }
                out.push('\n');
            }
        }
        TopicKind::EstimatedState => {
            estimate_header(&mut out);
            for s in rec.decode::<EstimatedState>(kind) {
                any = true;
                estimate_row(&mut out, rel(s.header.stamp_ns), &s);
            }
        }
        TopicKind::GroundTruth => {
            estimate_header(&mut out);
            for s in rec.decode::<GroundTruth>(kind) {
                any = true;
                estimate_row(&mut out, rel(s.state.header.stamp_ns), &s.state);
            }
        }
        TopicKind::Trajectory => {
            out.push_str("stamp_s,seq,trajectory_id,t0_robot_s,knot_dt,knot_count,transition_count,planner_iteration,converged,final_plan,solve_ms,cost,estimated_state_seq\n");
            for t in rec.decode::<Trajectory>(kind) {
                any = true;
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{},{}",
                    rel(t.header.stamp_ns),
                    t.header.seq,
                    t.trajectory_id,
                    t.t0_robot_ns as f64 * 1e-9,
                    t.knot_dt,
                    t.knot_count,
                    t.transition_count,
                    t.planner_iteration,
                    t.converged,
                    t.final_plan,
                    t.solve_duration_ns as f64 * 1e-6,
                    t.cost,
                    t.estimated_state_seq
                );
            }
        }
        TopicKind::LoopStats => {
            out.push_str("stamp_s,seq,process,iterations,period_us,jitter_p50_us,jitter_p99_us,jitter_max_us,deadline_misses,dropped_inputs,invalid_inputs,state_code\n");
            for l in rec.decode::<LoopStats>(kind) {
                any = true;
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{},{},{},{}",
                    rel(l.header.stamp_ns),
                    l.header.seq,
                    l.process_name(),
                    l.iterations,
                    l.period_us,
                    l.jitter_p50_us,
                    l.jitter_p99_us,
                    l.jitter_max_us,
                    l.deadline_misses,
                    l.dropped_inputs,
                    l.invalid_inputs,
                    l.state_code
                );
            }
        }
        TopicKind::ScenarioEvent => {
            out.push_str("stamp_s,seq,robot_time_s,kind,vx,vy,vz,duration_s,value\n");
            for e in rec.decode::<ScenarioEvent>(kind) {
                any = true;
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{}",
                    rel(e.header.stamp_ns),
                    e.header.seq,
                    e.robot_time_ns as f64 * 1e-9,
                    e.kind,
                    e.vector[0],
                    e.vector[1],
                    e.vector[2],
                    e.duration_s,
                    e.value
                );
            }
        }
        TopicKind::OperatorCommand => {
            out.push_str("stamp_s,seq,mode\n");
            for o in rec.decode::<OperatorCommand>(kind) {
                any = true;
                let _ = writeln!(out, "{},{},{}", rel(o.header.stamp_ns), o.header.seq, o.mode);
            }
        }
    }
    any.then_some(out)
}

/// Every plan's knots, one row per knot: which plan (`trajectory_id`, `final_plan`, the state
/// time `t0_robot_s` it starts from), the knot's index and robot time, its planned contact mask
/// (bit i = SDK leg i) and base position. What a gait diagram of the plans needs (the paper's
/// Figs. 11-12: the planned contact sequence after a push against the gait's). `None` without
/// plans.
pub fn plan_knots_csv(rec: &Recording) -> Option<String> {
    let mut out = String::from("trajectory_id,final_plan,t0_robot_s,knot,t_robot_s,contact_mask,px,py,pz\n");
    let mut any = false;
    for t in rec.decode::<Trajectory>(TopicKind::Trajectory) {
        any = true;
        let t0 = t.t0_robot_ns as f64 * 1e-9;
        for (k, knot) in t.knots().iter().enumerate() {
            let _ = writeln!(
                out,
                "{},{},{},{k},{},{},{},{},{}",
                t.trajectory_id,
                t.final_plan,
                t0,
                t0 + k as f64 * t.knot_dt,
                knot.contact_mask,
                knot.q[0],
                knot.q[1],
                knot.q[2]
            );
        }
    }
    any.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reader::RecordedMessage;

    #[test]
    fn plan_knots_are_one_row_per_valid_knot_with_its_time_and_mask() {
        let mut plan = Trajectory::new_boxed();
        plan.trajectory_id = 7;
        plan.final_plan = 1;
        plan.t0_robot_ns = 610_000_000;
        plan.knot_dt = 0.01;
        plan.knot_count = 3;
        plan.knots[1].contact_mask = 0b1001;
        plan.knots[2].q[1] = 0.25;
        plan.knots[3].contact_mask = 0b1111; // past knot_count: not exported
        let data = crate::kind::as_bytes(&*plan).to_vec();
        let rec = Recording { messages: vec![RecordedMessage { kind: TopicKind::Trajectory, log_time: 1, sequence: 0, data }], ..Default::default() };
        let text = plan_knots_csv(&rec).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows.len(), 4, "{text}");
        assert_eq!(rows[2], "7,1,0.61,1,0.62,9,0,0,0");
        assert!(rows[3].starts_with("7,1,0.61,2,0.63") && rows[3].ends_with(",0,0,0.25,0"), "{}", rows[3]);
        assert!(plan_knots_csv(&Recording::default()).is_none());
    }
}
