//! Instant QP (one-step force QP, unitree_guide's `BalanceCtrl` form): desired body
//! accelerations from PD on pose and velocity, then
//!
//! min ‖A f − b‖²_S + α‖f‖²_W + β‖f − f_prev‖²  s.t. friction pyramid, f_min ≤ f_z ≤ f_max,
//!
//! with A = [I … I; [r_1]× … [r_4]×] over the stance feet only and
//! b = [m (a_des − g); I_w ω̇_des].

use nalgebra::{Matrix3, Matrix6xX, UnitQuaternion, Vector3, Vector6};

use crate::qp::DenseQp;
use crate::srbd::{rot_z, skew, Body};
use crate::ControlError;

/// Instant QP settings (unitree_guide's A1 values where it has them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IqpSettings {
    /// Position gains (x, y, z), 1/s².
    pub kp_pos: [f64; 3],
    /// Velocity gains, 1/s.
    pub kd_pos: [f64; 3],
    /// Orientation gain (log-map error), 1/s².
    pub kp_rot: [f64; 3],
    /// Angular-velocity gain, 1/s.
    pub kd_rot: [f64; 3],
    /// Clamp of the desired linear acceleration, m/s².
    pub max_acc: [f64; 3],
    /// Clamp of the desired angular acceleration, rad/s².
    pub max_alpha: [f64; 3],
    /// Wrench weights S (force x, y, z, torque x, y, z).
    pub s: [f64; 6],
    /// Force weight α and its per-axis scale W.
    pub alpha: f64,
    /// Per-axis scale W of the force weight.
    pub w: [f64; 3],
    /// Weight β of the change from the previous forces.
    pub beta: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Normal-force lower bound on a stance foot, N.
    pub f_min: f64,
    /// Normal-force upper bound on a stance foot, N.
    pub f_max: f64,
}

impl Default for IqpSettings {
    fn default() -> Self {
        Self {
            kp_pos: [20.0, 20.0, 100.0],
            kd_pos: [20.0, 20.0, 20.0],
            kp_rot: [400.0, 400.0, 400.0],
            kd_rot: [50.0, 50.0, 50.0],
            max_acc: [3.0, 3.0, 5.0],
            // unitree_guide clamps at ±40/±40/±10 rad/s²; on this plant that clamp saturated
            // during a 0.5 m/s lateral push at the start of a stance and the robot rolled over
            // (4 of 8 push phases fell); twice the clamp survives all 16 phases tried.
            max_alpha: [80.0, 80.0, 20.0],
            s: [20.0, 20.0, 50.0, 450.0, 450.0, 450.0],
            alpha: 0.001,
            w: [10.0, 10.0, 4.0],
            beta: 0.1,
            mu: 0.4,
            f_min: 0.0,
            f_max: 180.0,
        }
    }
}

/// The body's measured state and its reference, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyTarget {
    /// Desired CoM position, m.
    pub p: Vector3<f64>,
    /// Desired CoM velocity, m/s.
    pub v: Vector3<f64>,
    /// Desired yaw, rad (roll and pitch 0).
    pub yaw: f64,
}

/// The body's measured state, world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// CoM, m.
    pub p: Vector3<f64>,
    /// CoM velocity, m/s.
    pub v: Vector3<f64>,
    /// Orientation (world_R_base).
    pub rot: UnitQuaternion<f64>,
    /// Angular velocity, world axes, rad/s.
    pub omega: Vector3<f64>,
}

/// The Instant QP with its buffers and the previous solution.
#[derive(Debug, Clone)]
pub struct InstantQp {
    /// Settings.
    pub s: IqpSettings,
    /// The rigid body.
    pub body: Body,
    /// The QP of the last build.
    pub qp: DenseQp,
    /// Forces of the last successful solve (world), the β term's anchor.
    pub f_prev: [Vector3<f64>; 4],
    a: Matrix6xX<f64>,
    feet: [usize; 4],
    nfeet: usize,
}

impl InstantQp {
    /// A QP for `body` with settings `s`.
    pub fn new(body: Body, s: IqpSettings) -> Self {
        Self { s, body, qp: DenseQp::new(12, 24), f_prev: [Vector3::zeros(); 4], a: Matrix6xX::zeros(12), feet: [0; 4], nfeet: 0 }
    }

    /// Desired wrench b = [m (a_des − g); I_w ω̇_des] from PD on pose and velocity.
    pub fn desired_wrench(&self, x: &BodyState, t: &BodyTarget) -> Vector6<f64> {
        let s = &self.s;
        let ep = t.p - x.p;
        let ev = t.v - x.v;
        let rd = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(rot_z(t.yaw)));
        // log(R_d Rᵀ): the world-frame rotation vector that takes the body to the target.
        let er = (rd * x.rot.inverse()).scaled_axis();
        let mut acc = Vector3::zeros();
        let mut alpha = Vector3::zeros();
        for k in 0..3 {
            acc[k] = (s.kp_pos[k] * ep[k] + s.kd_pos[k] * ev[k]).clamp(-s.max_acc[k], s.max_acc[k]);
            alpha[k] = (s.kp_rot[k] * er[k] - s.kd_rot[k] * x.omega[k]).clamp(-s.max_alpha[k], s.max_alpha[k]);
        }
        let r = x.rot.to_rotation_matrix();
        let iw: Matrix3<f64> = r.matrix() * self.body.inertia * r.matrix().transpose();
        let g = Vector3::from(robot::GRAVITY_WORLD);
        let f = (acc - g) * self.body.mass;
        let tau = iw * alpha;
        Vector6::new(f.x, f.y, f.z, tau.x, tau.y, tau.z)
    }

    /// Sets up the QP for wrench `b`, lever arms `r` (foot − CoM, world) and stance `mask`.
    pub fn build(&mut self, b: &Vector6<f64>, r: &[Vector3<f64>; 4], mask: u8) -> Result<(), ControlError> {
        self.nfeet = 0;
        for i in 0..4 {
            if mask >> i & 1 == 1 {
                self.feet[self.nfeet] = i;
                self.nfeet += 1;
            }
        }
        let n = 3 * self.nfeet;
        let per = DenseQp::friction_row_count(self.s.f_min);
        self.qp.reset(n, per * self.nfeet)?;
        self.a.fill(0.0);
        for c in 0..self.nfeet {
            let i = self.feet[c];
            self.a.fixed_view_mut::<3, 3>(0, 3 * c).copy_from(&Matrix3::identity());
            self.a.fixed_view_mut::<3, 3>(3, 3 * c).copy_from(&skew(&r[i]));
        }
        let s = &self.s;
        // H = 2 (Aᵀ S A + α W + β I), g = −2 (Aᵀ S b + β f_prev).
        for p in 0..n {
            for q in 0..n {
                let mut v = 0.0;
                for k in 0..6 {
                    v += self.a[(k, p)] * s.s[k] * self.a[(k, q)];
                }
                self.qp.h[(p, q)] = 2.0 * v;
            }
            self.qp.h[(p, p)] += 2.0 * (s.alpha * s.w[p % 3] + s.beta);
            let atsb: f64 = (0..6).map(|k| self.a[(k, p)] * s.s[k] * b[k]).sum();
            self.qp.g[p] = -2.0 * (atsb + s.beta * self.f_prev[self.feet[p / 3]][p % 3]);
        }
        for c in 0..self.nfeet {
            self.qp.friction_rows(per * c, 3 * c, s.mu, s.f_min, s.f_max);
        }
        Ok(())
    }

    /// Solves the built QP; returns per-foot forces (world, zero off stance) and stores them as
    /// the next solve's `f_prev`. On error `f_prev` keeps the last good forces.
    pub fn solve(&mut self) -> Result<[Vector3<f64>; 4], ControlError> {
        let mut f = [Vector3::zeros(); 4];
        if self.nfeet == 0 {
            return Err(ControlError::NoStanceFeet);
        }
        self.qp.solve()?;
        for c in 0..self.nfeet {
            f[self.feet[c]] = Vector3::new(self.qp.x[3 * c], self.qp.x[3 * c + 1], self.qp.x[3 * c + 2]);
        }
        self.f_prev = f;
        Ok(f)
    }
}
