//! Time-varying LQR along the reference, on the simulator's own one-knot map.
//!
//! The plant of knot k is F_k(x, u) = the simulator (the file's `SimParams`) run for one knot
//! from x with the constant feed-forward torque u (kp = kd = 0, no contact warm start, the
//! knot's raw mask). Its Jacobians at (x̂_k, û_k) are taken by central finite differences in the
//! chart's tangent (SDK layout, `SdkChart::q_integrate` for configuration perturbations,
//! `state_difference` for the result), so every contact the knot makes or breaks is inside the
//! linearisation — this is **not** the planner's A1 hybrid model with saltation matrices
//! (`planner::system::A1`), it is the plant the check rolls out on.
//!
//! The gains come from the finite-horizon discrete Riccati recursion with diagonal weights
//! ([`Weights`]), terminal weight Q; the law is the stack's convention
//! **u = û_k + K_k · (x ⊖ x̂_k)**, evaluated at each knot and held for the knot (what F_k models).

use crate::format::GaitReference;
use dynamics::chart::SdkChart;
use nalgebra::{DVector, SMatrix, SVector};
use robot::{NDX, NQ, NUM_MOTORS, NV};
use sim::{MotorCommand, SimParams, SimState, Simulator};

/// 12 × 36 gain.
pub type Gain = SMatrix<f64, NUM_MOTORS, NDX>;
type Amat = SMatrix<f64, NDX, NDX>;
type Bmat = SMatrix<f64, NDX, NUM_MOTORS>;

/// Diagonal LQR weights on the SDK tangent [base position, base rotation, joints, base linear
/// velocity, base angular velocity, joint rates] and on the 12 joint torques.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Weights {
    /// Base position (m⁻²).
    pub base_position: f64,
    /// Base rotation (rad⁻²).
    pub base_rotation: f64,
    /// Joint angles.
    pub joint: f64,
    /// Base linear velocity.
    pub base_linear_velocity: f64,
    /// Base angular velocity.
    pub base_angular_velocity: f64,
    /// Joint rates.
    pub joint_rate: f64,
    /// Joint torques (N⁻²·m⁻²).
    pub torque: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self { base_position: 100.0, base_rotation: 100.0, joint: 10.0, base_linear_velocity: 1.0, base_angular_velocity: 1.0, joint_rate: 0.1, torque: 0.01 }
    }
}

impl Weights {
    fn q_diag(&self) -> SVector<f64, NDX> {
        SVector::from_fn(|i, _| match i {
            0..=2 => self.base_position,
            3..=5 => self.base_rotation,
            6..=17 => self.joint,
            18..=20 => self.base_linear_velocity,
            21..=23 => self.base_angular_velocity,
            _ => self.joint_rate,
        })
    }
}

/// Finite-difference step in the tangent and in the torques.
const EPS_X: f64 = 1e-5;
const EPS_U: f64 = 1e-4;

struct KnotMap {
    sim: Simulator,
    chart: SdkChart,
    ticks: u32,
    s: SimState,
}

impl KnotMap {
    fn new(params: SimParams, ticks: u32) -> Result<Self, sim::SimError> {
        let sim = Simulator::a1(params)?;
        let chart = SdkChart::new(sim.motor_map());
        let s = SimState::at_rest(DVector::zeros(NQ));
        Ok(Self { sim, chart, ticks, s })
    }

    /// F(x, u) in the topic layout.
    fn run(&mut self, q: &[f64; NQ], v: &[f64; NV], mask: u8, u: &[f64; NUM_MOTORS]) -> Result<([f64; NQ], [f64; NV]), sim::SimError> {
        self.s = SimState::at_rest(DVector::from_column_slice(self.chart.q_to_model(q).as_slice()));
        self.s.v.copy_from_slice(self.chart.v_to_model(v).as_slice());
        self.s.contact_mask = mask;
        let cmd = MotorCommand::torques(u);
        for _ in 0..self.ticks {
            self.sim.step(&mut self.s, &cmd)?;
        }
        Ok((self.chart.q_from_model(self.s.q.as_slice()), self.chart.v_from_model(self.s.v.as_slice())))
    }

    /// x ⊕ (dq, dv) for a tangent perturbation of entry `i` by `h`.
    fn perturbed(&self, q: &[f64; NQ], v: &[f64; NV], i: usize, h: f64) -> Result<([f64; NQ], [f64; NV]), dynamics::DynamicsError> {
        let (mut qp, mut vp) = (*q, *v);
        if i < NV {
            let mut d = [0.0; NV];
            d[i] = h;
            qp = self.chart.q_integrate(q, &d)?;
        } else {
            vp[i - NV] += h;
        }
        Ok((qp, vp))
    }

    /// (A, B) of F at (x, u).
    fn jacobians(&mut self, q: &[f64; NQ], v: &[f64; NV], mask: u8, u: &[f64; NUM_MOTORS]) -> Result<(Amat, Bmat), String> {
        let e = |x: String| x;
        let y0 = self.run(q, v, mask, u).map_err(|x| e(x.to_string()))?;
        let mut a = Amat::zeros();
        let mut b = Bmat::zeros();
        for i in 0..NDX {
            let mut col = [[0.0; NDX]; 2];
            for (s, sign) in [1.0, -1.0].iter().enumerate() {
                let (qp, vp) = self.perturbed(q, v, i, sign * EPS_X).map_err(|x| x.to_string())?;
                let y = self.run(&qp, &vp, mask, u).map_err(|x| x.to_string())?;
                col[s] = self.chart.state_difference(&y0.0, &y0.1, &y.0, &y.1).map_err(|x| x.to_string())?;
            }
            for r in 0..NDX {
                a[(r, i)] = (col[0][r] - col[1][r]) / (2.0 * EPS_X);
            }
        }
        for j in 0..NUM_MOTORS {
            let mut col = [[0.0; NDX]; 2];
            for (s, sign) in [1.0, -1.0].iter().enumerate() {
                let mut up = *u;
                up[j] += sign * EPS_U;
                let y = self.run(q, v, mask, &up).map_err(|x| x.to_string())?;
                col[s] = self.chart.state_difference(&y0.0, &y0.1, &y.0, &y.1).map_err(|x| x.to_string())?;
            }
            for r in 0..NDX {
                b[(r, j)] = (col[0][r] - col[1][r]) / (2.0 * EPS_U);
            }
        }
        Ok((a, b))
    }
}

/// The gains K_0 … K_{n−1} for the first `n` knots of `r` (backward Riccati from Q at knot n).
pub fn gains(r: &GaitReference, n: usize, w: &Weights) -> Result<Vec<Gain>, String> {
    let n = n.min(r.knots.len());
    let mut map = KnotMap::new(r.meta.sim, r.meta.ticks_per_knot).map_err(|e| e.to_string())?;
    let mut ab = Vec::with_capacity(n);
    for kn in &r.knots[..n] {
        let q: [f64; NQ] = kn.q.as_slice().try_into().map_err(|_| "q size")?;
        let v: [f64; NV] = kn.v.as_slice().try_into().map_err(|_| "v size")?;
        let u: [f64; NUM_MOTORS] = kn.u.as_slice().try_into().map_err(|_| "u size")?;
        ab.push(map.jacobians(&q, &v, kn.raw_mask, &u)?);
    }
    let q = Amat::from_diagonal(&w.q_diag());
    let rr = SMatrix::<f64, NUM_MOTORS, NUM_MOTORS>::identity() * w.torque;
    let mut p = q;
    let mut ks = vec![Gain::zeros(); n];
    for k in (0..n).rev() {
        let (a, b) = &ab[k];
        let pb = p * b;
        let h = rr + b.transpose() * pb;
        let g = pb.transpose() * a;
        let chol = h.cholesky().ok_or_else(|| format!("knot {k}: R + BᵀPB is not positive definite"))?;
        let kk = -chol.solve(&g);
        let acl = a + b * kk;
        p = q + a.transpose() * p * acl;
        p = (p + p.transpose()) * 0.5;
        if !p.iter().all(|x| x.is_finite()) {
            return Err(format!("knot {k}: the Riccati recursion diverged"));
        }
        ks[k] = kk;
    }
    Ok(ks)
}
