//! The estimator: orientation from the IMU, contacts from foot force, base position and velocity
//! from the linear KF, joints passed through. Pure library, no IPC: the process feeds it
//! `LowState`s and publishes what it writes.

use dynamics::{foot_kinematics_in_base, Data, Model, MotorMap};
use glam::{DQuat, DVec3};
use msgs::conventions::{quat_from_xyzw, quat_to_xyzw};
use robot::GRAVITY_WORLD;
use msgs::{EstimatedState, LowState, HEALTH_DEGRADED, HEALTH_STALE_INPUT, HEALTH_TIME_RESET};
use nalgebra::{DVector, Vector3};
use robot::{NUM_LEGS, NUM_MOTORS};

use crate::config::EstimatorConfig;
use crate::contact::ContactDetector;
use crate::kf::{LegMeasurement, LinearKf};

/// Why the estimator could not start.
#[derive(Debug, thiserror::Error)]
pub enum EstimatorError {
    /// The robot model could not be built.
    #[error("robot model: {0}")]
    Model(String),
    /// A setting is out of range.
    #[error("config: {0}")]
    Config(String),
}

/// Longest step the filter integrates in one prediction (a longer gap is split), s.
const MAX_DT: f64 = 0.005;

/// Longest forward step of robot time between two `LowState`s that the filter integrates, ns.
/// A longer step, or any backward step, is a time discontinuity (a clock reset, a restarted
/// bridge, a corrupt time): the filter is reset instead (see [`Estimator::update`]). So one
/// sample far in the future costs at most one reset, never an unbounded integration.
pub const MAX_GAP_NS: u64 = 50_000_000;

/// How long (robot time) the output carries [`HEALTH_TIME_RESET`] after a reset, ns.
pub const TIME_RESET_FLAG_NS: u64 = 100_000_000;

/// A time discontinuity the estimator reset on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeJump {
    /// Robot time of the previous sample, ns.
    pub from_ns: u64,
    /// Robot time of the sample that jumped, ns.
    pub to_ns: u64,
}

/// State estimator for the A1.
pub struct Estimator {
    model: Model<f64>,
    data: Data<f64>,
    map: MotorMap,
    q: DVector<f64>,
    v: DVector<f64>,
    kf: LinearKf,
    contact: ContactDetector,
    /// Removes the yaw of the first IMU sample, so the estimate starts facing +x.
    yaw_offset: Option<DQuat>,
    last_robot_ns: Option<u64>,
    last_accel_world: DVec3,
    last_input: Option<LowState>,
    time_resets: u64,
    last_time_jump: Option<TimeJump>,
    /// Robot time until which the output carries HEALTH_TIME_RESET.
    time_reset_flag_until_ns: Option<u64>,
}

impl Estimator {
    /// Build the A1 model and the filter.
    pub fn new(cfg: &EstimatorConfig) -> Result<Self, EstimatorError> {
        cfg.contact.check().map_err(EstimatorError::Config)?;
        let model = Model::a1().map_err(|e| EstimatorError::Model(e.to_string()))?;
        let data = Data::new(&model);
        let map = MotorMap::new(&model).map_err(|e| EstimatorError::Model(e.to_string()))?;
        let mut q = DVector::zeros(model.nq);
        q[6] = 1.0;
        let v = DVector::zeros(model.nv);
        Ok(Self {
            kf: LinearKf::new(cfg.kf.clone(), robot::FOOT_RADIUS),
            contact: ContactDetector::new(cfg.contact.clone()),
            model,
            data,
            map,
            q,
            v,
            yaw_offset: None,
            last_robot_ns: None,
            last_accel_world: DVec3::ZERO,
            last_input: None,
            time_resets: 0,
            last_time_jump: None,
            time_reset_flag_until_ns: None,
        })
    }

    /// Leg kinematics at the sample's joint state, with the base orientation `rot` and body rate `omega`.
    fn leg_measurement(&mut self, ls: &LowState, rot: DQuat, omega: DVec3, trust: [f64; NUM_LEGS]) -> LegMeasurement {
        let qj: [f64; NUM_MOTORS] = std::array::from_fn(|i| ls.motors[i].q);
        let dqj: [f64; NUM_MOTORS] = std::array::from_fn(|i| ls.motors[i].dq);
        self.map.motors_to_q(&qj, &mut self.q).expect("q has nq entries");
        self.map.motors_to_v(&dqj, &mut self.v).expect("v has nv entries");
        foot_kinematics_in_base(&self.model, &mut self.data, &self.q, &self.v).expect("sizes fixed at construction");
        let mut m = LegMeasurement { foot_offset_world: [Vector3::zeros(); NUM_LEGS], base_velocity_from_leg: [Vector3::zeros(); NUM_LEGS], trust };
        for leg in 0..NUM_LEGS {
            let r = &self.data.feet.position_in_base[leg];
            let rd = &self.data.feet.velocity_in_base[leg];
            let r = DVec3::new(r[0], r[1], r[2]);
            let rd = DVec3::new(rd[0], rd[1], rd[2]);
            let off = rot * r;
            let vel = -(rot * (omega.cross(r) + rd));
            m.foot_offset_world[leg] = Vector3::new(off.x, off.y, off.z);
            m.base_velocity_from_leg[leg] = Vector3::new(vel.x, vel.y, vel.z);
        }
        m
    }

    /// Fuse one validated `LowState` and write the estimate into `out` (header left to the
    /// publisher). The first sample initialises the filter assuming the robot stands on flat ground.
    pub fn update(&mut self, ls: &LowState, out: &mut EstimatedState) {
        let q_imu = quat_from_xyzw(&ls.imu.quaternion_xyzw).normalize();
        let yaw_offset = *self.yaw_offset.get_or_insert_with(|| {
            DQuat::from_rotation_z(-robot::attitude::yaw(&quat_to_xyzw(q_imu)))
        });
        let rot = (yaw_offset * q_imu).normalize();
        let omega = DVec3::from_array(ls.imu.gyroscope);
        let accel_world = rot * DVec3::from_array(ls.imu.accelerometer) + DVec3::from_array(GRAVITY_WORLD);

        let t_now = ls.robot_time_ns;
        // Judged against the previous input's robot time, not the stale-input predictions' (which
        // advance with the wall clock and may run ahead of a lock-step simulator's clock).
        let jump = self.last_input.map(|l| l.robot_time_ns).filter(|&t| t_now < t || t_now - t > MAX_GAP_NS);
        if jump.is_some() {
            self.contact.restart_debounce();
        }
        self.contact.update(&ls.foot_force, t_now);
        let trust = self.contact.trust();
        let m = self.leg_measurement(ls, rot, omega, trust);
        match (self.last_robot_ns, jump) {
            (None, _) => {
                // Initial height: the feet on the ground under the base.
                let z = (0..NUM_LEGS).map(|i| -m.foot_offset_world[i].z + robot::FOOT_RADIUS).sum::<f64>() / NUM_LEGS as f64;
                self.kf.reset(Vector3::new(0.0, 0.0, z), &m.foot_offset_world);
            }
            (Some(_), Some(from_ns)) => {
                // A time discontinuity: what happened in between is unknown. Restart the filter
                // where it last was, at rest with the initial covariance, the feet re-anchored
                // by the kinematics; flag the output for a while.
                let p = self.kf.position();
                self.kf.reset(p, &m.foot_offset_world);
                self.time_resets += 1;
                self.last_time_jump = Some(TimeJump { from_ns, to_ns: t_now });
                self.time_reset_flag_until_ns = Some(t_now.saturating_add(TIME_RESET_FLAG_NS));
            }
            (Some(t), None) => {
                // 0 ≤ t_now − t ≤ MAX_GAP_NS (t ≥ the previous input's time): at most
                // MAX_GAP_NS / MAX_DT prediction steps.
                let mut dt = t_now.saturating_sub(t) as f64 * 1e-9;
                let a = Vector3::new(accel_world.x, accel_world.y, accel_world.z);
                while dt > 0.0 {
                    let h = dt.min(MAX_DT);
                    self.kf.predict(h, &a, &trust);
                    dt -= h;
                }
                self.kf.update(&m);
            }
        }
        self.last_robot_ns = Some(t_now);
        self.last_accel_world = accel_world;
        self.last_input = Some(*ls);
        let flags = match self.time_reset_flag_until_ns {
            Some(until) if t_now < until => HEALTH_TIME_RESET,
            _ => {
                self.time_reset_flag_until_ns = None;
                0
            }
        };
        self.write(out, rot, omega, ls, flags);
    }

    /// Time discontinuities the filter was reset on since start (see [`MAX_GAP_NS`]).
    pub fn time_resets(&self) -> u64 {
        self.time_resets
    }

    /// The most recent time discontinuity, if any.
    pub fn last_time_jump(&self) -> Option<TimeJump> {
        self.last_time_jump
    }

    /// Whether a `LowState` has been fused yet.
    pub fn has_input(&self) -> bool {
        self.last_input.is_some()
    }

    /// No new `LowState` arrived: propagate by `dt` s at constant velocity (the last acceleration
    /// is not trusted after a gap) and write a sample flagged `stale input`. Returns false if the
    /// filter has never seen an input.
    pub fn predict_only(&mut self, dt: f64, out: &mut EstimatedState) -> bool {
        let Some(ls) = self.last_input else { return false };
        let trust = [0.0; NUM_LEGS];
        // A long wall-clock gap (the process was stopped) integrates at most MAX_GAP_NS; NaN or
        // negative integrates nothing.
        let dt = if dt.is_nan() { 0.0 } else { dt.clamp(0.0, MAX_GAP_NS as f64 * 1e-9) };
        let mut left = dt;
        while left > 0.0 {
            let h = left.min(MAX_DT);
            self.kf.predict(h, &Vector3::zeros(), &trust);
            left -= h;
        }
        let t = self.last_robot_ns.unwrap_or(0).saturating_add((dt * 1e9) as u64);
        self.last_robot_ns = Some(t);
        let q_imu = quat_from_xyzw(&ls.imu.quaternion_xyzw).normalize();
        let rot = (self.yaw_offset.unwrap_or(DQuat::IDENTITY) * q_imu).normalize();
        let mut ls2 = ls;
        ls2.robot_time_ns = t;
        self.write(out, rot, DVec3::from_array(ls.imu.gyroscope), &ls2, HEALTH_STALE_INPUT);
        true
    }

    fn write(&self, out: &mut EstimatedState, rot: DQuat, omega: DVec3, ls: &LowState, extra_flags: u32) {
        out.low_state_seq = ls.header.seq;
        out.robot_time_ns = ls.robot_time_ns;
        let p = self.kf.position();
        out.base_position = [p.x, p.y, p.z];
        out.base_orientation_xyzw = quat_to_xyzw(rot);
        let v = self.kf.velocity();
        out.base_linear_velocity_world = [v.x, v.y, v.z];
        out.base_angular_velocity_body = omega.to_array();
        for i in 0..NUM_MOTORS {
            out.joint_q[i] = ls.motors[i].q;
            out.joint_dq[i] = ls.motors[i].dq;
        }
        for leg in 0..NUM_LEGS {
            let f = self.kf.foot(leg);
            out.foot_position_world[leg] = [f.x, f.y, f.z];
        }
        out.contact_probability = self.contact.probabilities();
        out.contact_mask = self.contact.mask();
        out.covariance_diagonal = self.kf.covariance_diagonal();
        let mut flags = extra_flags;
        if out.contact_mask == 0 {
            flags |= HEALTH_DEGRADED;
        }
        out.health_flags = flags;
    }
}
