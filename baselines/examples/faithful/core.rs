// The faithfulness comparison, shared by `examples/faithful/main.rs` and `tests/faithful.rs`, `tests/encode.rs`.
//
// Two runs of the same trot against `sim::Simulator` at 1 kHz, ground truth as the estimate:
// - **in-process**: `Locomotion::step` → its motor command → the simulator (centroidal's `trot`
//   example path);
// - **through the tracker**: the same tick → `BaselinePlanner::fill` (the `Trajectory` the process
//   publishes) → `tracker::TrackingLaw::track` at that estimate → the tracker's motor commands →
//   the simulator. No IPC.
// On the second run every tick also compares, at the measured joint state, the torque the boards
// get from the tracker's commands with the torque the in-process command gives (knot 0), and with
// the tracker one tick late (knot 1 of the previous plan, as after a missed plan).

use baselines::planner::SolveTiming;
use baselines::{BaselinePlanner, PlannerConfig};
use centroidal::PlannerKind;
use dynamics::chart::SdkChart;
use msgs::{EstimatedState, MotorCmd, Trajectory};
use nalgebra::Vector3;
use sim::{MotorCommand, MotorTarget, SimParams, SimState, Simulator};

/// What one comparison found.
#[derive(Debug, Clone, Copy, Default)]
pub struct Comparison {
    /// Ticks compared.
    pub ticks: u64,
    /// Largest |τ_tracker − τ_in-process| over motors and ticks, at the estimate (knot 0), N·m.
    pub max_knot0_torque_diff: f64,
    /// Ticks where the in-process net torque exceeded the joint limit (the tracker clamps its law there).
    pub clamped_ticks: u64,
    /// Largest |τ| difference when the tracker used the previous plan's knot 1 instead, N·m (RMS over motors).
    pub max_knot1_torque_rms_diff: f64,
    /// Largest base position difference between the two runs, m.
    pub max_base_position_diff_m: f64,
    /// Base position difference at the end, m.
    pub final_base_position_diff_m: f64,
    /// Forward distance travelled in the in-process run, m.
    pub distance_in_process_m: f64,
    /// Forward distance travelled in the tracker run, m.
    pub distance_tracker_m: f64,
    /// Either run fell (`robot::fall`).
    pub fell: bool,
}

/// The in-process command as the simulator's motor command.
pub fn to_sim_in_process(c: &centroidal::Command) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..12 {
        m.motors[i] = MotorTarget { q: c.q[i], dq: c.dq[i], tau: c.tau[i], kp: c.kp[i], kd: c.kd[i] };
    }
    m
}

/// The tracker's motor commands as the simulator's.
pub fn to_sim_tracker(c: &[MotorCmd; 12]) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..12 {
        m.motors[i] = MotorTarget { q: c[i].q, dq: c[i].dq, tau: c[i].tau, kp: c[i].kp, kd: c[i].kd };
    }
    m
}

/// The estimate of a simulator state (ground truth), robot time `t_ns`.
pub fn estimate_of(chart: &SdkChart, s: &SimState, t_ns: u64, seq: u64) -> EstimatedState {
    let mut e = EstimatedState::default();
    let (q, v) = chart.state_from_model(&dynamics::chart::State::from_iterator(s.q.iter().chain(s.v.iter()).cloned()));
    e.set_from_qv(&q, &v);
    e.contact_mask = s.contact_mask;
    e.robot_time_ns = t_ns;
    e.header.seq = seq;
    e
}

/// Board torque of `m` at joint state (q, dq).
fn board(m: &MotorCmd, q: f64, dq: f64) -> f64 {
    m.tau + m.kp * (m.q - q) + m.kd * (m.dq - dq)
}

/// Runs both paths for `duration_s` and compares them.
/// `board_lookahead_s`: the tracker's board-target lookahead (0 compares the encoding alone: the
/// in-process command targets the sample's reference; the stack's tracker looks one tick ahead).
pub fn compare(kind: PlannerKind, duration_s: f64, board_lookahead_s: f64) -> Result<Comparison, Box<dyn std::error::Error>> {
    let cfg = PlannerConfig::default();
    let mut sim = Simulator::a1(SimParams::default())?;
    let chart = SdkChart::new(sim.motor_map());
    let start = sim.stand_state(&robot::STAND_POSE, 0.0)?;
    let dt_ns = (sim.params().dt * 1e9).round() as u64;
    let steps = (duration_s / sim.params().dt).round() as u64;
    let ground = sim.params().contact.ground_height;
    let mut out = Comparison::default();

    // In-process.
    let mut a = start.clone();
    let mut planner_a = BaselinePlanner::new(kind, &cfg)?;
    let mut base_a = Vec::with_capacity(steps as usize);
    for k in 0..steps {
        let est = estimate_of(&chart, &a, k * dt_ns, k + 1);
        let cmd = planner_a.step(&est).map_err(|e| format!("{e}"))?;
        sim.step(&mut a, &to_sim_in_process(&cmd))?;
        base_a.push(a.base_position());
        let r = a.base_rotation();
        let p = a.base_position();
        out.fell |= robot::fall::fell(&[p.x, p.y, p.z], &[r.i, r.j, r.k, r.w], ground);
    }

    // Through the encoding and the tracker's law.
    let model = dynamics::Model::a1()?;
    let map = dynamics::MotorMap::new(&model)?;
    let mut law = tracker::TrackingLaw::new(model, map).with_board_lookahead(board_lookahead_s);
    let mut late_law = {
        let model = dynamics::Model::a1()?;
        let map = dynamics::MotorMap::new(&model)?;
        tracker::TrackingLaw::new(model, map).with_board_lookahead(board_lookahead_s)
    };
    let mut plan = Trajectory::new_boxed();
    let mut previous = Trajectory::new_boxed();
    let mut b = start;
    let mut planner_b = BaselinePlanner::new(kind, &cfg)?;
    for k in 0..steps {
        let est = estimate_of(&chart, &b, k * dt_ns, k + 1);
        let cmd = planner_b.step(&est).map_err(|e| format!("{e}"))?;
        std::mem::swap(&mut plan, &mut previous);
        planner_b.fill(&mut plan, &est, &cmd, SolveTiming::default());
        let o = law.track(&plan, &est).ok_or("the plan does not cover its own estimate")?;
        let late = if k > 0 { late_law.track(&previous, &est) } else { None };
        let mut rms = 0.0;
        for i in 0..12 {
            let (q, dq) = (est.joint_q[i], est.joint_dq[i]);
            let tau_in = cmd.tau[i] + cmd.kp[i] * (cmd.q[i] - q) + cmd.kd[i] * (cmd.dq[i] - dq);
            if tau_in.abs() > robot::TORQUE_LIMIT {
                out.clamped_ticks += 1;
            } else {
                out.max_knot0_torque_diff = out.max_knot0_torque_diff.max((board(&o.motors[i], q, dq) - tau_in).abs());
            }
            if let Some(l) = &late {
                rms += (board(&l.motors[i], q, dq) - tau_in).powi(2) / 12.0;
            }
        }
        out.max_knot1_torque_rms_diff = out.max_knot1_torque_rms_diff.max(rms.sqrt());
        sim.step(&mut b, &to_sim_tracker(&o.motors))?;
        let p = b.base_position();
        let d: Vector3<f64> = p - base_a[k as usize];
        out.max_base_position_diff_m = out.max_base_position_diff_m.max(d.norm());
        out.final_base_position_diff_m = d.norm();
        let r = b.base_rotation();
        out.fell |= robot::fall::fell(&[p.x, p.y, p.z], &[r.i, r.j, r.k, r.w], ground);
        out.ticks += 1;
    }
    let p0 = sim.stand_state(&robot::STAND_POSE, 0.0)?.base_position();
    out.distance_in_process_m = base_a.last().map_or(0.0, |p| p.x - p0.x);
    out.distance_tracker_m = b.base_position().x - p0.x;
    Ok(out)
}
