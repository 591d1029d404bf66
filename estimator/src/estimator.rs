//! The estimator: orientation from the IMU, contacts from foot force, base position and velocity
//! from the linear KF, joints passed through. Pure library, no IPC: the process feeds it
//! `LowState`s and publishes what it writes.

use dynamics::{foot_kinematics_in_base, Data, Model, MotorMap};
use glam::{DQuat, DVec3};
use msgs::conventions::{quat_from_xyzw, quat_to_xyzw, GRAVITY_WORLD};
use msgs::{EstimatedState, LowState, HEALTH_DEGRADED, HEALTH_STALE_INPUT};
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
            let (yaw, _, _) = q_imu.to_euler(glam::EulerRot::ZYX);
            DQuat::from_rotation_z(-yaw)
        });
        let rot = (yaw_offset * q_imu).normalize();
        let omega = DVec3::from_array(ls.imu.gyroscope);
        let accel_world = rot * DVec3::from_array(ls.imu.accelerometer) + DVec3::from_array(GRAVITY_WORLD);

        self.contact.update(&ls.foot_force, ls.robot_time_ns);
        let trust = self.contact.trust();
        let m = self.leg_measurement(ls, rot, omega, trust);
        match self.last_robot_ns {
            None => {
                // Initial height: the feet on the ground under the base.
                let z = (0..NUM_LEGS).map(|i| -m.foot_offset_world[i].z + robot::FOOT_RADIUS).sum::<f64>() / NUM_LEGS as f64;
                self.kf.reset(Vector3::new(0.0, 0.0, z), &m.foot_offset_world);
            }
            Some(t) => {
                let mut dt = ls.robot_time_ns.saturating_sub(t) as f64 * 1e-9;
                let a = Vector3::new(accel_world.x, accel_world.y, accel_world.z);
                while dt > 0.0 {
                    let h = dt.min(MAX_DT);
                    self.kf.predict(h, &a, &trust);
                    dt -= h;
                }
                self.kf.update(&m);
            }
        }
        self.last_robot_ns = Some(ls.robot_time_ns);
        self.last_accel_world = accel_world;
        self.last_input = Some(*ls);
        self.write(out, rot, omega, ls, 0);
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
        let mut left = dt;
        while left > 0.0 {
            let h = left.min(MAX_DT);
            self.kf.predict(h, &Vector3::zeros(), &trust);
            left -= h;
        }
        let t = self.last_robot_ns.unwrap_or(0) + (dt * 1e9) as u64;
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
