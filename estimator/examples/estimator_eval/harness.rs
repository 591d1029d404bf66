//! Runs the estimator library against the simulator without IPC: sim_bridge's `Bridge` plays the
//! robot (with the scenario's sensor noise), a joint PD controller holds a pose schedule, and every
//! tick's `LowState` goes through `Estimator::update`; the estimate is compared with the true state.

use std::time::Instant;

use estimator::{Estimator, EstimatorConfig};
use msgs::{EstimatedState, LowCmd, LowState, HEALTH_DEGRADED};
use sim_bridge::bridge::Bridge;
use sim_bridge::config::BridgeConfig;

/// Joint targets per tick.
pub type Schedule = fn(t_s: f64) -> [f64; 12];

/// What one run measured.
#[derive(Debug, Clone, Default)]
pub struct Accuracy {
    /// |estimated − true| base height at the end, m.
    pub final_height_err_m: f64,
    /// Largest |estimated − true| base height after the first second, m.
    pub max_height_err_m: f64,
    /// RMS of the base linear velocity error (3-D, world) after the first second, m/s.
    pub vel_rms_mps: f64,
    /// Median time of one `Estimator::update`, µs.
    pub update_us: f64,
    /// Robot times (s) at which `degraded` switched on and off.
    pub degraded_on_off: Vec<(f64, bool)>,
    /// Robot times (s) of the true all-feet-off-the-ground phases' start and end.
    pub airborne: Vec<(f64, f64)>,
    /// True liftoffs (a foot's contact ending) during the run.
    pub liftoffs: usize,
    /// RMS of the true base speed after the first second, m/s (how much there was to estimate).
    pub true_speed_rms_mps: f64,
}

/// The stand pose for all legs.
pub fn stand(_t: f64) -> [f64; 12] {
    robot::STAND_POSE
}

/// Stepping in place: diagonal pairs (FR+RL, then FL+RR) lift their feet in turn, 0.3 s each,
/// after standing for 1 s.
pub fn stepping(t: f64) -> [f64; 12] {
    let mut q = robot::STAND_POSE;
    if t < 1.0 {
        return q;
    }
    let phase = ((t - 1.0) / 0.3) as usize % 2;
    let lifted: [usize; 2] = if phase == 0 { [0, 3] } else { [1, 2] };
    for leg in lifted {
        q[3 * leg + 1] = 1.2;
        q[3 * leg + 2] = -2.3;
    }
    q
}

/// Run `scenario_toml` with `schedule` for its duration.
pub fn run(scenario_toml: &str, schedule: Schedule) -> Accuracy {
    let scenario = sim::Scenario::from_toml(scenario_toml).expect("scenario");
    let mut bridge = Bridge::new(&BridgeConfig::default(), &scenario).expect("bridge");
    let mut est = Estimator::new(&EstimatorConfig::default()).expect("estimator");
    let mut ls = LowState::default();
    let mut out = EstimatedState::default();
    let mut truth = EstimatedState::default();
    let map = *bridge.runner().simulator().motor_map();
    let mut acc = Accuracy::default();
    let (mut sq, mut n, mut times) = (0.0, 0usize, Vec::new());
    let mut degraded = false;
    let mut air_start: Option<f64> = None;
    let mut seq = 0;
    let (mut last_mask, mut speed_sq) = (0b1111u8, 0.0);
    while bridge.ended().is_none() {
        let t = bridge.robot_time_ns() as f64 * 1e-9;
        let mut cmd = LowCmd::default();
        cmd.header.schema_version = msgs::SCHEMA_VERSION;
        let target = schedule(t);
        for (i, m) in cmd.motors.iter_mut().enumerate() {
            let j = i % 3;
            (m.q, m.kp, m.kd, m.motor_mode) = (target[i], robot::STANCE_KP[j] * 1.5, robot::STANCE_KD[j], robot::wire::MODE_SERVO);
        }
        bridge.offer(&cmd, Instant::now()).expect("command");
        bridge.tick(false).expect("tick");
        let rt = bridge.robot_time_ns();
        let sensors = *bridge.sensors();
        let modes = bridge.motor_modes(false);
        sim_bridge::convert::fill_low_state(&mut ls, rt, &sensors, &modes);
        ls.header.seq = seq;
        seq += 1;
        let t0 = Instant::now();
        est.update(&ls, &mut out);
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        let feet = bridge.runner().foot_positions().expect("feet");
        let radius = bridge.foot_radius();
        let state = bridge.state().clone();
        sim_bridge::convert::fill_ground_truth(&mut truth, rt, 0, &state, &map, &feet, radius);
        let t = rt as f64 * 1e-9;
        if out.has_health(HEALTH_DEGRADED) != degraded {
            degraded = !degraded;
            acc.degraded_on_off.push((t, degraded));
        }
        match (truth.contact_mask == 0, air_start) {
            (true, None) => air_start = Some(t),
            (false, Some(s)) => {
                acc.airborne.push((s, t));
                air_start = None;
            }
            _ => {}
        }
        acc.liftoffs += (last_mask & !truth.contact_mask).count_ones() as usize;
        last_mask = truth.contact_mask;
        let h_err = (out.base_position[2] - truth.base_position[2]).abs();
        acc.final_height_err_m = h_err;
        if t > 1.0 {
            acc.max_height_err_m = acc.max_height_err_m.max(h_err);
            let dv: f64 = (0..3).map(|k| (out.base_linear_velocity_world[k] - truth.base_linear_velocity_world[k]).powi(2)).sum();
            sq += dv;
            speed_sq += truth.base_linear_velocity_world.iter().map(|x| x * x).sum::<f64>();
            n += 1;
        }
    }
    acc.vel_rms_mps = (sq / n.max(1) as f64).sqrt();
    acc.true_speed_rms_mps = (speed_sq / n.max(1) as f64).sqrt();
    acc.update_us = robot::stats::median(&mut times).unwrap_or(f64::NAN);
    acc
}

/// 10 s standing under the default sensor-noise profile.
pub const STAND_10S: &str = "name = \"stand\"\nduration-s = 10.0\nseed = 11\n[noise]\nenabled = true\n";
/// 6 s of stepping in place under noise.
pub const STEPPING_6S: &str = "name = \"stepping\"\nduration-s = 6.0\nseed = 12\n[noise]\nenabled = true\n";
/// Dropped from 0.11 m: every foot is off the ground for about 150 ms, then it stands.
pub const DROP_150MS: &str = "name = \"drop\"\nduration-s = 2.0\nseed = 13\n[initial]\nheight-m = 0.11\n[noise]\nenabled = true\n";
