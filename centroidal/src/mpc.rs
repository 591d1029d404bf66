//! Convex MPC (Di Carlo et al. 2018): the SRBD over N steps of dt, a QP in the stance feet's
//! forces only (swing feet's variables eliminated, as MIT does before qpOASES). Two forms with
//! one optimum: condensed (MIT's, below; the default) and sparse (states kept as variables,
//! dynamics as equalities; see [`MpcSettings::sparse`]).
//!
//! X = [x_1 … x_N] = Aqp x_0 + Bqp U with Aqp's block k = Ad^(k+1) and Bqp's block (k, j) =
//! Ad^(k−j) Bd (j ≤ k). Cost Σ‖x_k − x_ref,k‖²_Q + α‖u‖², i.e. H = 2(BqpᵀSBqp + αI),
//! g = 2BqpᵀS(Aqp x_0 − X_ref). Per stance foot and step: f_min ≤ f_z ≤ f_max and the
//! four-sided friction pyramid |f_x|, |f_y| ≤ μ f_z (five rows when f_min ≤ 0).

use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

use crate::qp::DenseQp;
use crate::srbd::{continuous, discretise, Body, NU, NX};
use crate::ControlError;

/// Convex MPC settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Step length, s (also the re-solve period).
    pub dt: f64,
    /// Horizon steps N (≤ 16).
    pub horizon: usize,
    /// State weights [rpy, p, ω, v] (the gravity state has weight 0).
    pub q: [f64; 12],
    /// Force weight α.
    pub alpha: f64,
    /// Friction coefficient of the pyramid.
    pub mu: f64,
    /// Normal-force bounds on a stance foot, N.
    pub f_min: f64,
    /// Normal-force bounds on a stance foot, N.
    pub f_max: f64,
    /// Solve the sparse form (forces and states as variables, the dynamics as equalities)
    /// instead of the condensed one. Same optimum (tested); measured on the trot's QPs with
    /// clarabel, the condensed form was faster (median 1.97 vs 2.29 ms under load), so it is
    /// the default.
    pub sparse: bool,
}

impl Default for MpcSettings {
    /// MIT's Mini Cheetah weights (a 9 kg robot, close to the A1's 12.8 kg), dt 25 ms, N = 10,
    /// μ 0.4; f_max 180 N as the A1 stacks use.
    fn default() -> Self {
        Self {
            dt: 0.025,
            horizon: 10,
            q: [0.25, 0.25, 10.0, 2.0, 2.0, 50.0, 0.0, 0.0, 0.3, 0.2, 0.2, 0.1],
            alpha: 4e-5,
            mu: 0.4,
            f_min: 0.0,
            f_max: 180.0,
            sparse: false,
        }
    }
}

/// Largest horizon the buffers hold.
pub const MAX_HORIZON: usize = 16;

/// The Convex MPC with its preallocated matrices.
#[derive(Debug, Clone)]
pub struct ConvexMpc {
    /// Settings.
    pub s: MpcSettings,
    /// The rigid body.
    pub body: Body,
    /// Discrete A of the last build.
    pub ad: SMatrix<f64, NX, NX>,
    /// Discrete B of the last build.
    pub bd: SMatrix<f64, NX, NU>,
    /// Condensed state matrix (13N × 13) of the last build.
    pub aqp: DMatrix<f64>,
    /// Condensed input matrix over all 12N forces (13N × 12N) of the last build.
    pub bqp: DMatrix<f64>,
    /// The QP of the last build.
    pub qp: DenseQp,
    // (step, foot) of each reduced variable triple, in order.
    vars: Vec<(usize, usize)>,
    br: DMatrix<f64>,
    sbr: DMatrix<f64>,
    err: DVector<f64>,
    powers: Vec<SMatrix<f64, NX, NX>>,
}

impl ConvexMpc {
    /// An MPC for `body` with settings `s` (horizon clamped to [1, MAX_HORIZON]).
    pub fn new(body: Body, mut s: MpcSettings) -> Self {
        s.horizon = s.horizon.clamp(1, MAX_HORIZON);
        let n = s.horizon;
        Self {
            s,
            body,
            ad: SMatrix::zeros(),
            bd: SMatrix::zeros(),
            aqp: DMatrix::zeros(NX * n, NX),
            bqp: DMatrix::zeros(NX * n, NU * n),
            qp: DenseQp::new(NU * n + NX * n, NX * n + 6 * 4 * n),
            vars: Vec::with_capacity(4 * n),
            br: DMatrix::zeros(NX * n, NU * n),
            sbr: DMatrix::zeros(NX * n, NU * n),
            err: DVector::zeros(NX * n),
            powers: vec![SMatrix::zeros(); n + 1],
        }
    }

    /// Builds the discrete model (Ad, Bd) at `yaw` with lever arms `r`.
    pub fn discretise_at(&mut self, yaw: f64, r: &[Vector3<f64>; 4]) {
        let (a, b) = continuous(&self.body, yaw, r);
        (self.ad, self.bd) = discretise(&a, &b, self.s.dt);
    }

    /// Builds the discrete model at `yaw` with lever arms `r` and the condensed matrices.
    pub fn condense(&mut self, yaw: f64, r: &[Vector3<f64>; 4]) {
        let n = self.s.horizon;
        self.discretise_at(yaw, r);
        self.powers[0] = SMatrix::identity();
        for k in 1..=n {
            self.powers[k] = self.ad * self.powers[k - 1];
        }
        for k in 0..n {
            self.aqp.fixed_view_mut::<NX, NX>(NX * k, 0).copy_from(&self.powers[k + 1]);
            for j in 0..n {
                let blk = if j <= k { self.powers[k - j] * self.bd } else { SMatrix::zeros() };
                self.bqp.fixed_view_mut::<NX, NU>(NX * k, NU * j).copy_from(&blk);
            }
        }
    }

    /// Sets up the QP: initial state `x0`, references `xref[k]` for x_{k+1}, stance masks
    /// `table[k]` for step k (bit i = SDK leg i), lever arms `r`, yaw for the linearisation.
    pub fn build(
        &mut self,
        x0: &SVector<f64, NX>,
        xref: &[SVector<f64, NX>],
        table: &[u8],
        yaw: f64,
        r: &[Vector3<f64>; 4],
    ) -> Result<(), ControlError> {
        let n = self.s.horizon;
        if xref.len() < n || table.len() < n {
            return Err(ControlError::BadInput("reference or table shorter than the horizon"));
        }
        self.vars.clear();
        for (k, &mask) in table.iter().enumerate().take(n) {
            for foot in 0..4 {
                if mask >> foot & 1 == 1 {
                    self.vars.push((k, foot));
                }
            }
        }
        let nv = 3 * self.vars.len();
        if nv == 0 {
            return self.qp.reset(0, 0);
        }
        if self.s.sparse {
            return self.build_sparse(x0, xref, yaw, r);
        }
        self.condense(yaw, r);
        let per = DenseQp::friction_row_count(self.s.f_min);
        self.qp.reset(nv, per * self.vars.len())?;
        // Reduced input matrix and its row-weighted copy S·Br.
        for (c, &(k, foot)) in self.vars.iter().enumerate() {
            for j in 0..3 {
                let src = self.bqp.column(NU * k + 3 * foot + j);
                self.br.column_mut(3 * c + j).copy_from(&src);
            }
        }
        for row in 0..NX * n {
            let w = self.weight(row % NX);
            for c in 0..nv {
                self.sbr[(row, c)] = w * self.br[(row, c)];
            }
        }
        let br = self.br.columns(0, nv);
        let sbr = self.sbr.columns(0, nv);
        self.qp.h.view_mut((0, 0), (nv, nv)).gemm_tr(2.0, &br, &sbr, 0.0);
        for i in 0..nv {
            self.qp.h[(i, i)] += 2.0 * self.s.alpha;
        }
        // err = Aqp x0 − Xref; g = 2 (S Br)ᵀ err.
        for k in 0..n {
            let pred = self.powers[k + 1] * x0;
            self.err.fixed_rows_mut::<NX>(NX * k).copy_from(&(pred - xref[k]));
        }
        self.qp.g.rows_mut(0, nv).gemv_tr(2.0, &sbr, &self.err, 0.0);
        for c in 0..self.vars.len() {
            self.qp.friction_rows(per * c, 3 * c, self.s.mu, self.s.f_min, self.s.f_max);
        }
        Ok(())
    }

    /// The sparse form: z = [U (stance forces), x_1 … x_N]; cost Σ w (x − x_ref)² + α‖U‖²;
    /// equalities x_{k+1} − Ad x_k − Bd u_k = 0 (x_0 given); the same force rows.
    fn build_sparse(&mut self, x0: &SVector<f64, NX>, xref: &[SVector<f64, NX>], yaw: f64, r: &[Vector3<f64>; 4]) -> Result<(), ControlError> {
        let n = self.s.horizon;
        self.discretise_at(yaw, r);
        let nu = 3 * self.vars.len();
        let meq = NX * n;
        let per = DenseQp::friction_row_count(self.s.f_min);
        self.qp.reset_with_equalities(nu + NX * n, meq, per * self.vars.len())?;
        for i in 0..nu {
            self.qp.h[(i, i)] = 2.0 * self.s.alpha;
        }
        for k in 0..n {
            for st in 0..NX {
                let (w, col) = (self.weight(st), nu + NX * k + st);
                self.qp.h[(col, col)] = 2.0 * w;
                self.qp.g[col] = -2.0 * w * xref[k][st];
            }
        }
        let ax0 = self.ad * x0;
        for k in 0..n {
            let row = NX * k;
            for i in 0..NX {
                self.qp.c[(row + i, nu + NX * k + i)] = 1.0;
                if k == 0 {
                    self.qp.d[row + i] = ax0[i];
                } else {
                    for j in 0..NX {
                        self.qp.c[(row + i, nu + NX * (k - 1) + j)] = -self.ad[(i, j)];
                    }
                }
            }
        }
        for (c, &(k, foot)) in self.vars.iter().enumerate() {
            for i in 0..NX {
                for j in 0..3 {
                    self.qp.c[(NX * k + i, 3 * c + j)] = -self.bd[(i, 3 * foot + j)];
                }
            }
            self.qp.friction_rows(meq + per * c, 3 * c, self.s.mu, self.s.f_min, self.s.f_max);
        }
        Ok(())
    }

    fn weight(&self, state: usize) -> f64 {
        if state < 12 { self.s.q[state] } else { 0.0 }
    }

    /// Solves the built QP; returns the first step's forces per foot (world, zero off stance).
    pub fn solve(&mut self) -> Result<[Vector3<f64>; 4], ControlError> {
        let mut f = [Vector3::zeros(); 4];
        if self.vars.is_empty() {
            return Ok(f);
        }
        self.qp.solve()?;
        for (c, &(k, foot)) in self.vars.iter().enumerate() {
            if k == 0 {
                f[foot] = Vector3::new(self.qp.x[3 * c], self.qp.x[3 * c + 1], self.qp.x[3 * c + 2]);
            }
        }
        Ok(f)
    }

    /// Full force trajectory of the last solve: `u[12k + 3i + j]` (zeros for swing feet).
    pub fn forces_over_horizon(&self, out: &mut [f64]) {
        out.iter_mut().for_each(|x| *x = 0.0);
        for (c, &(k, foot)) in self.vars.iter().enumerate() {
            for j in 0..3 {
                if let Some(o) = out.get_mut(NU * k + 3 * foot + j) {
                    *o = self.qp.x[3 * c + j];
                }
            }
        }
    }
}
