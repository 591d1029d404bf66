//! The MPC bouncing-ball experiment of Sec. VI-A.
//!
//! **Target:** the optimal single-bounce HiLQR trajectory from 4 m to 2.5 m at rest in 1 s
//! (Δ = 1 ms, N = 1000; Table I's objective with x_des = [2.5, 0]: R = 5×10⁻⁴ per knot,
//! Q_N = 100 I, seeded by free fall, solved to |δJ| ≤ 10⁻⁸).
//!
//! **MPC:** at every one of the 1001 knots the HiLQR MPC solves a horizon from the measured
//! state and the plant (the same ball, event-driven) is advanced by Δ with the first input.
//! Convergence per step is |δJ| < 10⁻⁴ (eq. 21). The horizon, the perturbation and the
//! weights are ours (the paper states none of them): see [`BallMpcConfig::vi_a`].

use crate::integrator::{step, IntegratorSettings};
use crate::mpc::{HybridReference, Mpc, MpcError, MpcSettings, TrackingWeights};
use crate::solver::settings::LineSearchSettings;
use crate::solver::{SolveStatus, Solver, SolverSettings};
use crate::system::{Input, State};
use crate::systems::{BallMode, BouncingBall};
use crate::trajectory::Trajectory;
use crate::InputEffortCost;
use nalgebra::{Matrix1, Matrix2};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Target knots: 1000 steps of 1 ms.
pub const VI_A_TARGET_STEPS: usize = 1000;
/// MPC steps of the experiment (one per target knot).
pub const VI_A_STEPS: usize = 1001;

/// The target trajectory: HiLQR trajectory optimisation 4 m → 2.5 m at rest in 1 s with one
/// bounce.
pub fn vi_a_target() -> Result<Trajectory<BallMode, 2, 1>, crate::SolverError> {
    let n = VI_A_TARGET_STEPS;
    let dt = 0.001;
    let cost = InputEffortCost { r: Matrix1::new(0.5 * dt), q_terminal: Matrix2::identity() * 100.0, x_des: State::<2>::new(2.5, 0.0), per_transition: 0.0 };
    let st = SolverSettings { convergence_tol: 1e-8, max_iterations: 300, ..SolverSettings::default() };
    let mut solver = Solver::new(BouncingBall::default(), cost, st, 0.0, dt, n, BallMode::Falling)?;
    let seed = vec![Input::<1>::zeros(); n];
    solver.solve(&State::<2>::new(4.0, 0.0), BallMode::Falling, &seed)?;
    Ok(solver.trajectory().clone())
}

/// The target with its hybrid extensions (padding past 1 s: at rest, hover input mg).
pub fn vi_a_reference() -> Result<HybridReference<BallMode, 2, 1>, MpcError> {
    let ball = BouncingBall::default();
    let traj = vi_a_target()?;
    Ok(HybridReference::new(&ball, &IntegratorSettings::default(), traj, Input::<1>::new(ball.mass * ball.gravity), 8)?)
}

/// Height weight of our VI-A Q (per knot, m⁻²); see [`vi_a_weights_for`].
pub const VI_A_Q_HEIGHT: f64 = 100.0;

/// Our VI-A weights (the paper gives none): per knot Q = diag(100, 1), R = 10⁻³,
/// Q_N = diag(1000, 10) before the target's impact; after it Q and Q_N are divided by e² (e =
/// 0.75), the factor by which the impact scales velocity and timing errors, so that a timing
/// error costs the same on either side of the impact (see [`TrackingWeights`]). The height
/// weight is large enough that the closed loop tracks the target within ≈ 0.1 m before the
/// impact enters the 50-knot horizon (Q = diag(1, 0.01) left a 1.2 m lag at that horizon).
pub fn vi_a_weights_for(target: &Trajectory<BallMode, 2, 1>) -> TrackingWeights<2, 1> {
    vi_a_weights_scaled(target, 1.0)
}

/// [`vi_a_weights_for`] with Q and Q_N multiplied by `q_scale`.
pub fn vi_a_weights_scaled(target: &Trajectory<BallMode, 2, 1>, q_scale: f64) -> TrackingWeights<2, 1> {
    vi_a_weights_with(target, q_scale, 0.01, true)
}

/// The VI-A weights with Q = q_scale·[`VI_A_Q_HEIGHT`]·diag(1, `q_velocity`), Q_N = 10·Q, and
/// the post-impact division by e² on or off (`post_impact_scaling`).
pub fn vi_a_weights_with(target: &Trajectory<BallMode, 2, 1>, q_scale: f64, q_velocity: f64, post_impact_scaling: bool) -> TrackingWeights<2, 1> {
    let e2 = if post_impact_scaling { BouncingBall::default().restitution.powi(2) } else { 1.0 };
    let q = Matrix2::new(1.0, 0.0, 0.0, q_velocity) * (q_scale * VI_A_Q_HEIGHT);
    let qn = q * 10.0;
    let impact = target.all_events().find(|(_, e)| e.from == BallMode::Falling).map_or(usize::MAX, |(k, _)| k);
    let post = |i: usize| i > impact;
    TrackingWeights {
        q: (0..=target.horizon()).map(|i| if post(i) { q / e2 } else { q }).collect(),
        r: vec![Matrix1::new(1e-3)],
        q_terminal: (0..=target.horizon()).map(|i| if post(i) { qn / e2 } else { qn }).collect(),
    }
}

/// [`vi_a_weights_for`] the VI-A target.
pub fn vi_a_weights() -> TrackingWeights<2, 1> {
    match vi_a_target() {
        Ok(t) => vi_a_weights_for(&t),
        Err(_) => TrackingWeights::constant(Matrix2::new(100.0, 0.0, 0.0, 1.0), Matrix1::new(1e-3), Matrix2::new(1000.0, 0.0, 0.0, 10.0)),
    }
}

/// One VI-A run's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallMpcConfig {
    /// MPC horizon N.
    pub horizon: usize,
    /// MPC steps (1001 in the paper).
    pub steps: usize,
    /// The perturbed initial state (the target starts at [4, 0]).
    pub x0: State<2>,
    /// Initial mode.
    pub mode0: BallMode,
    /// Hybrid cost update on/off.
    pub hybrid_update: bool,
    /// Line search.
    pub line_search: LineSearchSettings,
    /// Iteration cap per step.
    pub max_iterations: usize,
    /// Wall-clock budget per step (`None` in the experiment: the paper pauses the plant).
    pub time_budget: Option<Duration>,
    /// Multiplies Q and Q_N of [`vi_a_weights_for`].
    pub q_scale: f64,
    /// Velocity weight of Q relative to the height weight (ours: 0.01, i.e. Q = diag(100, 1)).
    pub q_velocity: f64,
    /// Divide the post-impact Q and Q_N by e² (ours: on).
    pub post_impact_scaling: bool,
    /// Longest timing error bridged by an extension, s (ours: 0.1; `f64::INFINITY`: always).
    pub max_extension: f64,
}

impl BallMpcConfig {
    /// Our VI-A choice: horizon 50 knots (0.05 s; the paper's MPC horizon is 50 timesteps, Sec.
    /// IV-B), initial perturbation x₀ = [4.5, 2] (0.5 m too high and rising at 2 m/s instead of
    /// at rest), 1001 steps, parallel line search, the weights of [`vi_a_weights_for`].
    pub fn vi_a(hybrid_update: bool) -> Self {
        Self {
            horizon: 50,
            steps: VI_A_STEPS,
            x0: State::<2>::new(4.5, 2.0),
            mode0: BallMode::Rising,
            hybrid_update,
            line_search: LineSearchSettings::parallel(12),
            max_iterations: 100,
            time_budget: None,
            q_scale: 1.0,
            q_velocity: 0.01,
            post_impact_scaling: true,
            max_extension: 0.1,
        }
    }
}

/// What one MPC step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallMpcStep {
    /// Solve status.
    pub status: SolveStatus,
    /// Iterations.
    pub iterations: usize,
    /// Final |δJ|.
    pub dj: f64,
    /// Final cost.
    pub cost: f64,
    /// Wall time of the solve (ms).
    pub solve_ms: f64,
    /// Line-search rollouts abandoned over their cost budget (`LineSearchSettings::early_stop`).
    pub abandoned: usize,
}

/// The closed-loop result of one VI-A run.
#[derive(Clone, Debug)]
pub struct BallMpcRun {
    /// Knot times t_i = iΔ, i = 0..=steps.
    pub t: Vec<f64>,
    /// Plant states x_i (steps + 1).
    pub xs: Vec<State<2>>,
    /// Plant modes.
    pub modes: Vec<BallMode>,
    /// Applied inputs u_i (steps).
    pub us: Vec<f64>,
    /// Per-step solve outcome.
    pub solves: Vec<BallMpcStep>,
    /// The target.
    pub target: Trajectory<BallMode, 2, 1>,
    /// Time of the target's impact (s).
    pub target_impact: f64,
}

impl BallMpcRun {
    /// Steps whose solve did not converge.
    pub fn unconverged(&self) -> usize {
        self.solves.iter().filter(|s| s.status != SolveStatus::Converged).count()
    }
    /// RMS over the steps of ‖x_i − x̂_i‖ (height in m and velocity in m/s, unweighted).
    pub fn rms_tracking_error(&self) -> f64 {
        let n = self.solves.len();
        let s: f64 = (0..n).map(|i| (self.xs[i] - self.target_state(i)).norm_squared()).sum();
        (s / n as f64).sqrt()
    }
    /// RMS over the steps of the height error |z_i − ẑ_i| (m).
    pub fn rms_height_error(&self) -> f64 {
        let n = self.solves.len();
        let s: f64 = (0..n).map(|i| (self.xs[i][0] - self.target_state(i)[0]).powi(2)).sum();
        (s / n as f64).sqrt()
    }
    /// Largest |u_i| with |t_i − t_impact| ≤ `window` (the target's impact).
    pub fn peak_input_near_impact(&self, window: f64) -> f64 {
        self.us.iter().enumerate().filter(|(i, _)| (self.t[*i] - self.target_impact).abs() <= window).map(|(_, u)| u.abs()).fold(0.0, f64::max)
    }
    /// Mean solve wall time (ms).
    pub fn mean_solve_ms(&self) -> f64 {
        self.solves.iter().map(|s| s.solve_ms).sum::<f64>() / self.solves.len().max(1) as f64
    }
    /// Mean iterations per step.
    pub fn mean_iterations(&self) -> f64 {
        self.solves.iter().map(|s| s.iterations as f64).sum::<f64>() / self.solves.len().max(1) as f64
    }
    fn target_state(&self, i: usize) -> State<2> {
        self.target.xs[i.min(self.target.horizon())]
    }
}

/// Runs the VI-A closed loop: MPC at every step, plant advanced by Δ with the first input.
pub fn run_ball_mpc(
    cfg: &BallMpcConfig,
    reference: &HybridReference<BallMode, 2, 1>,
    pool: Option<Arc<rayon::ThreadPool>>,
) -> Result<BallMpcRun, MpcError> {
    let ball = BouncingBall::default();
    let mut settings = MpcSettings::new(cfg.horizon);
    settings.hybrid_update = cfg.hybrid_update;
    settings.solver.line_search = cfg.line_search;
    settings.solver.max_iterations = cfg.max_iterations;
    settings.solver.time_budget = cfg.time_budget;
    settings.max_extension = cfg.max_extension;
    let weights = vi_a_weights_with(reference.trajectory(), cfg.q_scale, cfg.q_velocity, cfg.post_impact_scaling);
    let mut mpc = Mpc::new(ball, reference.clone(), weights, settings)?;
    mpc.solver_mut().set_thread_pool(pool);
    let target = reference.trajectory().clone();
    let dt = target.dt;
    let integ = IntegratorSettings::default();
    let mut events = Vec::with_capacity(integ.max_events_per_step);
    let (mut x, mut mode) = (cfg.x0, cfg.mode0);
    let target_impact = target.all_events().find(|(_, e)| e.from == BallMode::Falling).map_or(f64::NAN, |(_, e)| e.t);
    let mut run = BallMpcRun {
        t: Vec::with_capacity(cfg.steps + 1),
        xs: Vec::with_capacity(cfg.steps + 1),
        modes: Vec::with_capacity(cfg.steps + 1),
        us: Vec::with_capacity(cfg.steps),
        solves: Vec::with_capacity(cfg.steps),
        target_impact,
        target,
    };
    for i in 0..cfg.steps {
        let t = i as f64 * dt;
        run.t.push(t);
        run.xs.push(x);
        run.modes.push(mode);
        let start = Instant::now();
        let report = mpc.solve(i, &x, mode)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        let u = mpc.first_input();
        run.us.push(u[0]);
        let abandoned = report.history.iter().map(|h| h.line_search.abandoned).sum();
        run.solves.push(BallMpcStep { status: report.status, iterations: report.iterations, dj: report.dj, cost: report.cost, solve_ms, abandoned });
        events.clear();
        let (x1, m1) = step(&ball, &mut (), &integ, mode, t, &x, &u, dt, &mut events).map_err(|_| MpcError::Horizon { horizon: cfg.horizon, steps: i })?;
        x = x1;
        mode = m1;
    }
    run.t.push(cfg.steps as f64 * dt);
    run.xs.push(x);
    run.modes.push(mode);
    Ok(run)
}
