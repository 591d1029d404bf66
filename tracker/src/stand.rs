//! The stand-and-balance reference: gravity-compensating torques for four-foot stance and a gain
//! from a finite-horizon Riccati recursion on the stance linearisation.
//!
//! The stance dynamics (eq. 40-41, q̈ from `dynamics::stance_dynamics`) are discretised with
//! semi-implicit Euler, v⁺ = v + Δ·q̈(q, v, τ), q⁺ = q ⊕ Δ·v⁺, and linearised by central finite
//! differences in the tangent space at the stand pose (the analytical stance derivatives come with
//! the dynamics crate's second half). An infinite-horizon DARE on the full 36-state has no
//! stabilising solution — the stance constraints leave uncontrollable modes on the unit circle —
//! so the gain is the one a finite-horizon recursion of `horizon_steps` reaches from the terminal
//! cost: the same backward pass the solver uses. In the local (base-frame) chart the
//! linearisation does not depend on the base's x, y and yaw, so re-anchoring the stand at the
//! robot's current position and heading reuses the gain.

use dynamics::{stance_dynamics, stand_configuration, stand_torques, Data, Model, MotorMap, StanceSet};
use nalgebra::{DMatrix, DVector};
use robot::{NDX, NQ, NUM_LEGS, NUM_MOTORS, NV};
use serde::{Deserialize, Serialize};

use crate::chart::{Chart, QSdk, VSdk};

/// Weights and discretisation of the stand LQR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case", deny_unknown_fields)]
pub struct StandConfig {
    /// Step of the discretisation, s.
    pub dt: f64,
    /// Riccati steps from the terminal cost.
    pub horizon_steps: usize,
    /// State weight on base position error (per axis, base frame).
    pub q_base_position: f64,
    /// State weight on base orientation error (per axis).
    pub q_base_orientation: f64,
    /// State weight on joint position error.
    pub q_joint_position: f64,
    /// State weight on base linear velocity.
    pub q_base_linear_velocity: f64,
    /// State weight on base angular velocity.
    pub q_base_angular_velocity: f64,
    /// State weight on joint velocity.
    pub q_joint_velocity: f64,
    /// Input weight per joint torque.
    pub r_torque: f64,
    /// Weight on the tangential (x, y) ground-reaction forces, per N². The stance model holds the
    /// feet bilaterally, so without this an LQR happily uses internal tangential forces, which a
    /// lightly loaded foot cannot transmit: it slides. Penalising them keeps the gain
    /// friction-friendly.
    pub q_tangential_force: f64,
}

impl Default for StandConfig {
    fn default() -> Self {
        Self {
            dt: 0.002,
            horizon_steps: 1500,
            q_base_position: 2000.0,
            q_base_orientation: 2000.0,
            q_joint_position: 100.0,
            q_base_linear_velocity: 50.0,
            q_base_angular_velocity: 50.0,
            q_joint_velocity: 1.0,
            r_torque: 0.05,
            q_tangential_force: 3.0,
        }
    }
}

/// One knot of a constant reference: state, input, gain (topics' layout and chart).
#[derive(Debug, Clone)]
pub struct StandReference {
    /// Configuration (topics' layout).
    pub q: QSdk,
    /// Velocity (zero).
    pub v: VSdk,
    /// Gravity-compensating joint torques, SDK order, N·m.
    pub u: [f64; NUM_MOTORS],
    /// Gain, row-major 12 × 36 in the topics' chart.
    pub k: Vec<f64>,
    /// Stand contact forces per foot, world, N.
    pub grf: [[f64; 3]; NUM_LEGS],
}

/// Why the stand reference could not be built.
#[derive(Debug, thiserror::Error)]
pub enum StandError {
    /// The dynamics refused an input.
    #[error("dynamics: {0}")]
    Dynamics(String),
    /// The Riccati recursion met a singular input Hessian.
    #[error("Riccati recursion: R + BᵀPB is not positive definite")]
    Riccati,
}

fn dyn_err(e: impl std::fmt::Display) -> StandError {
    StandError::Dynamics(e.to_string())
}

/// One semi-implicit Euler step of the stance dynamics (model order), x = (q, v).
fn step(model: &Model<f64>, data: &mut Data<f64>, q: &DVector<f64>, v: &DVector<f64>, tau: &DVector<f64>, dt: f64) -> Result<(DVector<f64>, DVector<f64>), StandError> {
    let ddq = stance_dynamics(model, data, q, v, tau, StanceSet::ALL4).map_err(dyn_err)?.ddq.clone();
    let v1 = v + ddq * dt;
    let mut q1 = DVector::zeros(model.nq);
    dynamics::integrate(model, q, &(&v1 * dt), &mut q1).map_err(dyn_err)?;
    Ok((q1, v1))
}

/// The stance step's linearisation: x⁺ = A δx + B δu and the contact forces λ = C δx + D δu.
struct Linearisation {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
}

/// A (36×36), B (36×12, columns = SDK motors) of the discrete stance step at (q, 0, τ), and C, D of
/// the contact forces (12 rows: 3 per foot, world), model tangent order, by central differences.
fn linearise(model: &Model<f64>, data: &mut Data<f64>, map: &MotorMap, q: &DVector<f64>, tau: &DVector<f64>, dt: f64) -> Result<Linearisation, StandError> {
    let nv = model.nv;
    let v0 = DVector::zeros(nv);
    let h = 1e-6;
    let tangent_of = |data: &mut Data<f64>, dx: &DVector<f64>, dtau: &DVector<f64>| -> Result<DVector<f64>, StandError> {
        let mut qp = DVector::zeros(model.nq);
        dynamics::integrate(model, q, &dx.rows(0, nv).into_owned(), &mut qp).map_err(dyn_err)?;
        let vp = &v0 + dx.rows(nv, nv);
        let force = stance_dynamics(model, data, &qp, &vp, &(tau + dtau), StanceSet::ALL4).map_err(dyn_err)?.force.clone();
        let (q1, v1) = step(model, data, &qp, &vp, &(tau + dtau), dt)?;
        let (q1n, _) = step(model, data, q, &v0, tau, dt)?;
        let mut out = DVector::zeros(2 * nv + force.len());
        out.rows_mut(2 * nv, force.len()).copy_from(&force);
        let mut dq = DVector::zeros(nv);
        dynamics::difference(model, &q1n, &q1, &mut dq).map_err(dyn_err)?;
        out.rows_mut(0, nv).copy_from(&dq);
        out.rows_mut(nv, nv).copy_from(&v1);
        Ok(out)
    };
    let nf = 3 * model.feet.len();
    let mut ac = DMatrix::zeros(2 * nv + nf, 2 * nv);
    let zero_tau = DVector::zeros(nv);
    for j in 0..2 * nv {
        let mut dx = DVector::zeros(2 * nv);
        dx[j] = h;
        let plus = tangent_of(data, &dx, &zero_tau)?;
        dx[j] = -h;
        let minus = tangent_of(data, &dx, &zero_tau)?;
        ac.set_column(j, &((plus - minus) / (2.0 * h)));
    }
    let mut bd = DMatrix::zeros(2 * nv + nf, NUM_MOTORS);
    let zero_dx = DVector::zeros(2 * nv);
    for i in 0..NUM_MOTORS {
        let mut dtau = DVector::zeros(nv);
        dtau[map.v_index(i)] = h;
        let plus = tangent_of(data, &zero_dx, &dtau)?;
        dtau[map.v_index(i)] = -h;
        let minus = tangent_of(data, &zero_dx, &dtau)?;
        bd.set_column(i, &((plus - minus) / (2.0 * h)));
    }
    Ok(Linearisation {
        a: ac.rows(0, 2 * nv).into_owned(),
        b: bd.rows(0, 2 * nv).into_owned(),
        c: ac.rows(2 * nv, nf).into_owned(),
        d: bd.rows(2 * nv, nf).into_owned(),
    })
}

/// Finite-horizon discrete Riccati recursion with a stage cost δxᵀQδx + 2δxᵀNδu + δuᵀRδu;
/// returns the gain at the first step (u = K δx, K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ)).
pub fn riccati_gain(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, n: &DMatrix<f64>, steps: usize) -> Result<DMatrix<f64>, StandError> {
    let mut p = q.clone();
    let mut k = DMatrix::zeros(b.ncols(), a.ncols());
    for _ in 0..steps {
        let bt_p = b.transpose() * &p;
        let quu = r + &bt_p * b;
        let qux = &bt_p * a + n.transpose();
        let chol = quu.cholesky().ok_or(StandError::Riccati)?;
        k = -chol.solve(&qux);
        let acl = a + b * &k;
        p = q + k.transpose() * r * &k + n * &k + k.transpose() * n.transpose() + acl.transpose() * &p * &acl;
        p = (&p + p.transpose()) * 0.5;
    }
    Ok(k)
}

/// The stand reference at the stand pose (feet on flat ground at z = 0), anchored at base
/// position (x, y) and heading `yaw`.
pub struct StandPlanner {
    model: Model<f64>,
    data: Data<f64>,
    chart: Chart,
    q_model: DVector<f64>,
    base: StandReference,
}

impl StandPlanner {
    /// Build the model, the stand pose, its torques and the LQR gain.
    pub fn new(cfg: &StandConfig) -> Result<Self, StandError> {
        let model = Model::a1().map_err(dyn_err)?;
        let mut data = Data::new(&model);
        let map = MotorMap::new(&model).map_err(dyn_err)?;
        let q = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE).map_err(dyn_err)?;
        let tau = stand_torques(&model, &mut data, &q, StanceSet::ALL4).map_err(dyn_err)?.clone();
        let force = data.helpers.stand_force.clone();
        let mut tau_joints = tau.clone();
        tau_joints.rows_mut(0, 6).fill(0.0);
        let lin = linearise(&model, &mut data, &map, &q, &tau_joints, cfg.dt)?;
        let nv = model.nv;
        let mut qd = DVector::zeros(2 * nv);
        for i in 0..3 {
            qd[i] = cfg.q_base_position;
            qd[3 + i] = cfg.q_base_orientation;
            qd[nv + i] = cfg.q_base_linear_velocity;
            qd[nv + 3 + i] = cfg.q_base_angular_velocity;
        }
        for i in 6..nv {
            qd[i] = cfg.q_joint_position;
            qd[nv + i] = cfg.q_joint_velocity;
        }
        // Tangential force cost: S selects the x and y rows of each foot's force.
        let mut s = DMatrix::zeros(2 * model.feet.len(), lin.c.nrows());
        for f in 0..model.feet.len() {
            s[(2 * f, 3 * f)] = 1.0;
            s[(2 * f + 1, 3 * f + 1)] = 1.0;
        }
        let (sc, sd) = (&s * &lin.c, &s * &lin.d);
        let w = cfg.q_tangential_force;
        let qm = DMatrix::from_diagonal(&qd) + sc.transpose() * &sc * w;
        let rm = DMatrix::from_diagonal_element(NUM_MOTORS, NUM_MOTORS, cfg.r_torque) + sd.transpose() * &sd * w;
        let nm = sc.transpose() * &sd * w;
        let k_model = riccati_gain(&lin.a, &lin.b, &qm, &rm, &nm, cfg.horizon_steps)?;
        let chart = Chart::new(&model, map);
        // Columns from model tangent order to the topics' chart (rows are SDK motors already).
        let mut k = vec![0.0; NUM_MOTORS * NDX];
        for i in 0..NUM_MOTORS {
            for c in 0..NV {
                let mc = if c < 6 { c } else { chart.map().v_index(c - 6) };
                k[i * NDX + c] = k_model[(i, mc)];
                k[i * NDX + NV + c] = k_model[(i, nv + mc)];
            }
        }
        let u: [f64; NUM_MOTORS] = std::array::from_fn(|i| tau[chart.map().v_index(i)]);
        let grf = std::array::from_fn(|f| [force[3 * f], force[3 * f + 1], force[3 * f + 2]]);
        let base = StandReference { q: chart.q_from_model(&q), v: [0.0; NV], u, k, grf };
        let q_model = q;
        Ok(Self { model, data, chart, q_model, base })
    }

    /// The reference at the canonical anchor (x = y = 0, yaw = 0).
    pub fn canonical(&self) -> &StandReference {
        &self.base
    }

    /// The reference anchored at (x, y, yaw): same joints, torques and gain (the local chart makes
    /// them invariant), base moved and turned.
    pub fn anchored(&self, x: f64, y: f64, yaw: f64) -> StandReference {
        let mut r = self.base.clone();
        r.q[0] = x;
        r.q[1] = y;
        let (s, c) = (0.5 * yaw).sin_cos();
        // The canonical stand has a level base, so its orientation is the pure yaw rotation.
        r.q[3..7].copy_from_slice(&[0.0, 0.0, s, c]);
        let (cy, sy) = (yaw.cos(), yaw.sin());
        for f in r.grf.iter_mut() {
            let (fx, fy) = (f[0], f[1]);
            f[0] = cy * fx - sy * fy;
            f[1] = sy * fx + cy * fy;
        }
        r
    }

    /// The model (for the tracking law's chart).
    pub fn model(&self) -> &Model<f64> {
        &self.model
    }

    /// The stand configuration in model order.
    pub fn q_model(&self) -> &DVector<f64> {
        &self.q_model
    }

    /// One step of the nonlinear stance dynamics under u = u_ref + K·(x ⊖ x_ref) at the canonical
    /// anchor (for tests: the gain must bring a perturbed stand back).
    pub fn closed_loop_step(&mut self, q: &QSdk, v: &VSdk, dt: f64) -> Result<(QSdk, VSdk), StandError> {
        let dx = self.chart.state_difference(&self.model, &self.base.q, &self.base.v, q, v);
        let mut tau = DVector::zeros(self.model.nv);
        for i in 0..NUM_MOTORS {
            let mut ui = self.base.u[i];
            for (j, d) in dx.iter().enumerate() {
                ui += self.base.k[i * NDX + j] * d;
            }
            tau[self.chart.map().v_index(i)] = ui;
        }
        let mut qm = DVector::zeros(self.model.nq);
        let mut vm = DVector::zeros(self.model.nv);
        self.chart.q_to_model(q, &mut qm);
        self.chart.v_to_model(v, &mut vm);
        let (q1, v1) = step(&self.model, &mut self.data, &qm, &vm, &tau, dt)?;
        Ok((self.chart.q_from_model(&q1), self.chart.v_from_model(&v1)))
    }
}

/// Dimension check (compile-time facts used above).
const _: () = assert!(NQ == 19 && NV == 18 && NDX == 36);
