//! A body-sway plan for tests and demos: the base sways sideways with the feet where they stand,
//! joints from numerical leg IK, gravity-compensating torques at each knot's pose, gains from the
//! stand reference.

use dynamics::{foot_jacobians, foot_positions, stand_torques, Data, Model, MotorMap, StanceSet};
use msgs::Trajectory;
use nalgebra::{DVector, Matrix3, Vector3};
use robot::{NDX, NUM_LEGS, NUM_MOTORS, NV};

use crate::chart::Chart;
use crate::stand::StandReference;

/// Solves leg IK so that each foot stays at its world position while the base moves.
pub struct SwayPlanner {
    model: Model<f64>,
    data: Data<f64>,
    chart: Chart,
    stand: StandReference,
    feet: [Vector3<f64>; NUM_LEGS],
}

impl SwayPlanner {
    /// Sway around `stand` (an anchored stand reference): the feet are kept where the stand puts them.
    pub fn new(stand: StandReference) -> Result<Self, String> {
        let model = Model::a1().map_err(|e| e.to_string())?;
        let mut data = Data::new(&model);
        let map = MotorMap::new(&model).map_err(|e| e.to_string())?;
        let chart = Chart::new(&model, map);
        let mut q = DVector::zeros(model.nq);
        chart.q_to_model(&stand.q, &mut q);
        let p = foot_positions(&model, &mut data, &q).map_err(|e| e.to_string())?;
        let feet = std::array::from_fn(|i| p[i]);
        Ok(Self { model, data, chart, stand, feet })
    }

    /// Joint angles (SDK order) that keep the feet in place with the base at `base_y_offset`.
    pub fn joints_for(&mut self, base_y_offset: f64) -> [f64; NUM_MOTORS] {
        let mut q = DVector::zeros(self.model.nq);
        self.chart.q_to_model(&self.stand.q, &mut q);
        q[1] += base_y_offset;
        for _ in 0..20 {
            let p: Vec<Vector3<f64>> = foot_positions(&self.model, &mut self.data, &q).expect("sizes").to_vec();
            let j = foot_jacobians(&self.model, &mut self.data, &q).expect("sizes").clone();
            let mut worst: f64 = 0.0;
            for leg in 0..NUM_LEGS {
                let err = self.feet[leg] - p[leg];
                worst = worst.max(err.norm());
                let cols: [usize; 3] = std::array::from_fn(|k| self.chart.map().v_index(3 * leg + k));
                let jl = Matrix3::from_fn(|r, c| j[(3 * leg + r, cols[c])]);
                if let Some(inv) = jl.try_inverse() {
                    let dq = inv * err;
                    for k in 0..3 {
                        q[self.chart.map().q_index(3 * leg + k)] += dq[k];
                    }
                }
            }
            if worst < 1e-10 {
                break;
            }
        }
        std::array::from_fn(|i| q[self.chart.map().q_index(i)])
    }

    /// Fill `t` with a sway y(t) = a(t)·sin(2π (t − t_phase)/T) from robot time `t0_ns`, the
    /// amplitude a(t) ramping from 0 to A over the first period.
    #[allow(clippy::too_many_arguments)]
    pub fn fill(&mut self, t: &mut Trajectory, t0_ns: u64, phase0_ns: u64, amplitude: f64, period_s: f64, knots: usize, dt: f64, id: u64) {
        t.trajectory_id = id;
        t.t0_robot_ns = t0_ns;
        t.knot_dt = dt;
        t.knot_count = knots as u32;
        t.transition_count = 0;
        t.converged = 1;
        let w = 2.0 * std::f64::consts::PI / period_s;
        for k in 0..knots {
            let tk = (t0_ns.saturating_sub(phase0_ns)) as f64 * 1e-9 + k as f64 * dt;
            // y = a(t)·sin(ωt) with the amplitude ramped in over the first period, so the plan
            // starts at rest where the robot stands.
            let (ramp, dramp) = if tk < period_s { (tk / period_s, 1.0 / period_s) } else { (1.0, 0.0) };
            let y = amplitude * ramp * (w * tk).sin();
            let vy = amplitude * (ramp * w * (w * tk).cos() + dramp * (w * tk).sin());
            let h = 1e-4;
            let j0 = self.joints_for(y);
            let j1 = self.joints_for(y + vy * h);
            let kn = &mut t.knots[k];
            kn.q = self.stand.q;
            kn.q[1] += y;
            kn.q[7..].copy_from_slice(&j0);
            kn.v = [0.0; NV];
            // Base linear velocity is in the base frame; the stand is anchored with a yaw.
            let yaw = robot::attitude::yaw(&[self.stand.q[3], self.stand.q[4], self.stand.q[5], self.stand.q[6]]);
            kn.v[0] = yaw.sin() * vy;
            kn.v[1] = yaw.cos() * vy;
            for i in 0..NUM_MOTORS {
                kn.v[6 + i] = (j1[i] - j0[i]) / h;
            }
            // Gravity-compensating torques at this knot's pose: a plan's input must be consistent
            // with its states, or the feedback has to hold the offset (and, where the lateral
            // stiffness is close to gravity's negative stiffness, amplifies the motion).
            let mut qm = DVector::zeros(self.model.nq);
            self.chart.q_to_model(&kn.q, &mut qm);
            let tau = stand_torques(&self.model, &mut self.data, &qm, StanceSet::ALL4).expect("stand torques");
            kn.u = std::array::from_fn(|i| tau[self.chart.map().v_index(i)]);
            kn.k[..NUM_MOTORS * NDX].copy_from_slice(&self.stand.k);
            kn.grf = self.stand.grf;
            kn.contact_mask = 0b1111;
        }
    }
}
