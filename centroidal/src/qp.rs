//! A dense QP, `min ½ xᵀ H x + gᵀ x  s.t.  C_eq x = d_eq, C x ≤ d`, solved with clarabel.
//!
//! Both baselines' QPs are small and dense (≤ 120 variables), so they are written into
//! preallocated dense buffers and converted to clarabel's CSC form on each solve. Clarabel has
//! no warm start and builds its KKT system in `DefaultSolver::new`, so a solver is set up per
//! solve (that setup is inside the measured solve time, see `examples/solve_bench.rs`). The CSC
//! buffers are handed to clarabel and taken back, so their capacity is reused.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT};
use nalgebra::{DMatrix, DVector};

use crate::ControlError;

/// A dense QP with capacity for `n_max` variables and `m_max` inequality rows.
#[derive(Debug, Clone)]
pub struct DenseQp {
    /// Variables in use.
    pub n: usize,
    /// Inequality rows in use.
    pub m: usize,
    /// Equality rows in use (the first `meq` rows of `c` and `d`; the inequalities follow).
    pub meq: usize,
    /// Hessian (symmetric, the top-left n×n block is used).
    pub h: DMatrix<f64>,
    /// Linear cost (first n entries used).
    pub g: DVector<f64>,
    /// Inequality matrix (top-left m×n block used).
    pub c: DMatrix<f64>,
    /// Inequality bound (first m entries used).
    pub d: DVector<f64>,
    /// Solution of the last successful solve (first n entries).
    pub x: DVector<f64>,
    /// Interior-point iterations of the last solve.
    pub iterations: u32,
    p_colptr: Vec<usize>,
    p_rowval: Vec<usize>,
    p_nzval: Vec<f64>,
    a_colptr: Vec<usize>,
    a_rowval: Vec<usize>,
    a_nzval: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
}

impl DenseQp {
    /// Buffers for up to `n_max` variables and `m_max` rows.
    pub fn new(n_max: usize, m_max: usize) -> Self {
        Self {
            n: 0,
            m: 0,
            meq: 0,
            h: DMatrix::zeros(n_max, n_max),
            g: DVector::zeros(n_max),
            c: DMatrix::zeros(m_max, n_max),
            d: DVector::zeros(m_max),
            x: DVector::zeros(n_max),
            iterations: 0,
            p_colptr: Vec::with_capacity(n_max + 1),
            p_rowval: Vec::with_capacity(n_max * (n_max + 1) / 2),
            p_nzval: Vec::with_capacity(n_max * (n_max + 1) / 2),
            a_colptr: Vec::with_capacity(n_max + 1),
            a_rowval: Vec::with_capacity(m_max * n_max),
            a_nzval: Vec::with_capacity(m_max * n_max),
            q: Vec::with_capacity(n_max),
            b: Vec::with_capacity(m_max),
        }
    }

    /// Starts a problem of `n` variables and `m` inequality rows with zeroed data.
    pub fn reset(&mut self, n: usize, m: usize) -> Result<(), ControlError> {
        self.reset_with_equalities(n, 0, m)
    }

    /// Starts a problem of `n` variables, `meq` equality rows (first) and `m` inequality rows.
    pub fn reset_with_equalities(&mut self, n: usize, meq: usize, m: usize) -> Result<(), ControlError> {
        if n > self.h.nrows() || meq + m > self.c.nrows() {
            return Err(ControlError::QpTooLarge { n, m: meq + m });
        }
        self.n = n;
        self.meq = meq;
        self.m = m;
        let m = meq + m;
        self.h.view_mut((0, 0), (n, n)).fill(0.0);
        self.g.rows_mut(0, n).fill(0.0);
        self.c.view_mut((0, 0), (m, n)).fill(0.0);
        self.d.rows_mut(0, m).fill(0.0);
        Ok(())
    }

    /// Solves the problem set up in the buffers; on success the minimiser is in `x[..n]`.
    /// Fails (never panics) on non-finite data, a clarabel setup error, or any status other
    /// than solved / almost solved, and on a non-finite answer.
    pub fn solve(&mut self) -> Result<(), ControlError> {
        let (n, m) = (self.n, self.meq + self.m);
        let finite = self.h.view((0, 0), (n, n)).iter().all(|v| v.is_finite())
            && self.g.rows(0, n).iter().all(|v| v.is_finite())
            && self.c.view((0, 0), (m, n)).iter().all(|v| v.is_finite())
            && self.d.rows(0, m).iter().all(|v| v.is_finite());
        if !finite {
            return Err(ControlError::NonFiniteData);
        }
        // Upper triangle of H (symmetrised), column by column; explicit zeros are skipped.
        self.p_colptr.clear();
        self.p_rowval.clear();
        self.p_nzval.clear();
        self.p_colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                let v = 0.5 * (self.h[(i, j)] + self.h[(j, i)]);
                if v != 0.0 {
                    self.p_rowval.push(i);
                    self.p_nzval.push(v);
                }
            }
            self.p_colptr.push(self.p_rowval.len());
        }
        self.a_colptr.clear();
        self.a_rowval.clear();
        self.a_nzval.clear();
        self.a_colptr.push(0);
        for j in 0..n {
            for i in 0..m {
                let v = self.c[(i, j)];
                if v != 0.0 {
                    self.a_rowval.push(i);
                    self.a_nzval.push(v);
                }
            }
            self.a_colptr.push(self.a_rowval.len());
        }
        self.q.clear();
        self.q.extend(self.g.rows(0, n).iter());
        self.b.clear();
        self.b.extend(self.d.rows(0, m).iter());

        let p = CscMatrix::new(n, n, std::mem::take(&mut self.p_colptr), std::mem::take(&mut self.p_rowval), std::mem::take(&mut self.p_nzval));
        let a = CscMatrix::new(m, n, std::mem::take(&mut self.a_colptr), std::mem::take(&mut self.a_rowval), std::mem::take(&mut self.a_nzval));
        let result = Self::run(&p, &self.q, &a, &self.b, self.meq);
        // Take the buffers back so their capacity serves the next solve.
        (self.p_colptr, self.p_rowval, self.p_nzval) = (p.colptr, p.rowval, p.nzval);
        (self.a_colptr, self.a_rowval, self.a_nzval) = (a.colptr, a.rowval, a.nzval);
        let (x, iterations) = result?;
        self.iterations = iterations;
        if x.len() != n || !x.iter().all(|v| v.is_finite()) {
            return Err(ControlError::SolverFailed("non-finite solution"));
        }
        self.x.rows_mut(0, n).copy_from_slice(&x);
        Ok(())
    }

    fn run(p: &CscMatrix<f64>, q: &[f64], a: &CscMatrix<f64>, b: &[f64], meq: usize) -> Result<(Vec<f64>, u32), ControlError> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            // Presolve drops rows it deems free; our rows are all finite, keep the pattern exact.
            .presolve_enable(false)
            .max_iter(100)
            // Refinement polishes each KKT solve beyond what the 1e-8 stopping tolerances need;
            // off, the MPC's median solve drops by ~15 % (examples/solve_bench.rs) and the status
            // check below still rejects anything not (almost) solved.
            .iterative_refinement_enable(false)
            .build()
            .map_err(|_| ControlError::SolverFailed("settings"))?;
        let cones = [ZeroConeT(meq), NonnegativeConeT(b.len() - meq)];
        let cones = if meq == 0 { &cones[1..] } else { &cones[..] };
        let mut solver =
            DefaultSolver::new(p, q, a, b, cones, settings).map_err(|_| ControlError::SolverFailed("setup"))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok((solver.solution.x.clone(), solver.solution.iterations)),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(ControlError::Infeasible),
            _ => Err(ControlError::SolverFailed("no solution")),
        }
    }

    /// Rows [`DenseQp::friction_rows`] writes per foot: 5, or 6 when `f_min > 0` (with f_min ≤ 0
    /// the pyramid's faces already imply f_z ≥ 0, MIT's five-row block).
    pub fn friction_row_count(f_min: f64) -> usize {
        if f_min > 0.0 { 6 } else { 5 }
    }

    /// Writes one foot's rows at `row` on the variable triple at `col`: the four faces
    /// ±f_x − μ f_z ≤ 0, ±f_y − μ f_z ≤ 0 of the pyramid, f_z ≤ f_max and, when f_min > 0,
    /// −f_z ≤ −f_min. Returns the rows written ([`DenseQp::friction_row_count`]).
    pub fn friction_rows(&mut self, row: usize, col: usize, mu: f64, f_min: f64, f_max: f64) -> usize {
        let c = &mut self.c;
        for (k, axis) in [(0, 0), (2, 1)] {
            c[(row + k, col + axis)] = 1.0;
            c[(row + k, col + 2)] = -mu;
            c[(row + k + 1, col + axis)] = -1.0;
            c[(row + k + 1, col + 2)] = -mu;
            self.d[row + k] = 0.0;
            self.d[row + k + 1] = 0.0;
        }
        c[(row + 4, col + 2)] = 1.0;
        self.d[row + 4] = f_max;
        if f_min > 0.0 {
            c[(row + 5, col + 2)] = -1.0;
            self.d[row + 5] = -f_min;
        }
        Self::friction_row_count(f_min)
    }

    /// Largest violation of the inequalities `C x ≤ d` at `x` (0 when feasible).
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        (self.meq..self.meq + self.m)
            .map(|i| (0..self.n).map(|j| self.c[(i, j)] * x[j]).sum::<f64>() - self.d[i])
            .fold(0.0, f64::max)
    }
}
