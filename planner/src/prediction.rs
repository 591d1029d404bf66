//! How well the backward pass's model predicts the rollout engine over one knot: the
//! measurement behind the choice of the discrete step ([`crate::StepModel`]) and of the
//! substep size (planner.md M2).
//!
//! For a knot (x, mode, u) and a perturbation (δx, δu), the engine rolls out x and x ⊕ δx
//! open loop (zero gains: u and u + δu held, through the motor split with kp = kd = 0); the
//! model predicts the difference of the end states as A δx + B δu, with (A, B) linearised
//! exactly as the solver does (`linearize_step`, the event placed at the end of the knot with
//! Ξ or D_xR built from the engine's x⁻). The error is reported relative to the size of the
//! actual difference.

use crate::rollout::SimRollout;
use crate::system::{Torques, A1};
use crate::target::Stand;
use dynamics::chart::{State, StateTangent};
use dynamics::StanceSet;
use hilqr::rollout::{BatchRollout, LinearPolicy, PolicyScratch, RolloutBuffer, RolloutError, RolloutShape, RolloutSpec};
use hilqr::solver::linearize::linearize_step;
use hilqr::solver::Gains;
use hilqr::system::{InputMatrix, TangentMatrix};
use hilqr::{HybridSystem, IntegratorSettings, StepLinearization, StepMethod, Trajectory, TransitionLinearization};
use robot::{NDX, NUM_MOTORS, NX};

/// One knot to predict from.
#[derive(Clone, Copy, Debug)]
pub struct KnotCase {
    /// Start state.
    pub x: State,
    /// Start mode (contact mask).
    pub mode: StanceSet,
    /// Held input.
    pub u: Torques,
}

/// The outcome of one prediction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictionError {
    /// ‖prediction − actual‖ / ‖actual‖ (tangent 2-norm).
    pub relative: f64,
    /// ‖actual‖.
    pub actual_norm: f64,
    /// Contact events of the nominal rollout in the knot.
    pub events: usize,
    /// Mode at the end of the nominal knot.
    pub end_mode: StanceSet,
}

/// Rolls out one knot open loop from `x` with `u` held.
pub fn rollout_once(
    a1: &A1,
    engine: &SimRollout,
    dt: f64,
    substeps: usize,
    x: &State,
    mode: StanceSet,
    u: &Torques,
) -> Result<RolloutBuffer<StanceSet, NX, NUM_MOTORS>, RolloutError> {
    let shape = RolloutShape { knots: 1, substeps, max_events_per_step: 8, forces_per_knot: engine.forces_per_knot() };
    let mut traj = Trajectory::<StanceSet, NX, NUM_MOTORS>::new(1, 0.0, dt, mode, 8);
    traj.xs[0] = *x;
    traj.xs[1] = *x;
    traj.us[0] = *u;
    let gains = Gains::<NDX, NUM_MOTORS>::new(1);
    let integ = IntegratorSettings { method: StepMethod::Exact, ..Default::default() };
    let policy =
        LinearPolicy { system: a1, integrator: &integ, rule: hilqr::ExtensionRule::None, traj: &traj, gains: &gains, alpha: 0.0, tag: 1, budget: None };
    let mut scratch = PolicyScratch::new(a1.create_data(), 4, 1);
    let mut ws = engine.create_workspace(&shape);
    let mut out = RolloutBuffer::new(&shape, 0.0, dt, mode);
    let spec = RolloutSpec { t0: 0.0, dt, substeps, x0: *x, mode0: mode };
    engine.rollout(&spec, &policy, &mut scratch, &mut ws, &mut out)?;
    Ok(out)
}

/// The one-knot prediction error of `a1`'s step model (with `transition` through events,
/// placed as `placement` says) against `engine` for `case` perturbed by (δx, δu).
#[allow(clippy::too_many_arguments)]
pub fn one_knot_error(
    a1: &A1,
    engine: &SimRollout,
    transition: TransitionLinearization,
    placement: StepLinearization,
    dt: f64,
    substeps: usize,
    case: &KnotCase,
    dx: &StateTangent,
    du: &Torques,
) -> Result<PredictionError, RolloutError> {
    let nominal = rollout_once(a1, engine, dt, substeps, &case.x, case.mode, &case.u)?;
    let x_pert = a1.integrate(&case.x, dx);
    let perturbed = rollout_once(a1, engine, dt, substeps, &x_pert, case.mode, &(case.u + du))?;
    let actual = a1.difference(&nominal.traj.xs[1], &perturbed.traj.xs[1]);
    let (mut a, mut b) = (TangentMatrix::<NDX>::zeros(), InputMatrix::<NDX, NUM_MOTORS>::zeros());
    let integ = IntegratorSettings { method: StepMethod::Exact, ..Default::default() };
    let mut data = a1.create_data();
    linearize_step(a1, &mut data, &integ, transition, placement, case.mode, 0.0, dt, &case.x, &case.u, &nominal.traj.events[0], &mut a, &mut b, None);
    let predicted = a * dx + b * du;
    let n = actual.norm();
    Ok(PredictionError {
        relative: (predicted - actual).norm() / n.max(1e-300),
        actual_norm: n,
        events: nominal.traj.events[0].len(),
        end_mode: nominal.traj.modes[1],
    })
}

/// The knots of the standard check: a four-foot stand, a two-foot stance (FR, RL; FL and RR
/// held 3-4 cm up), a touchdown (FL and RR 2 mm above the ground, coming down) and a liftoff
/// (FL's calf flexed hard from the stand).
pub fn standard_cases(a1: &A1, stand: &Stand) -> [(&'static str, KnotCase); 4] {
    let calf = |leg: usize| a1.motor_map().q_index(3 * leg + 2);
    let calf_v = |leg: usize| robot::NQ + a1.motor_map().v_index(3 * leg + 2);
    let mut two = stand.x;
    for leg in [1, 2] {
        two[calf(leg)] -= 0.25;
    }
    let mut touchdown = stand.x;
    for leg in [1, 2] {
        touchdown[calf(leg)] -= 0.012;
        touchdown[calf_v(leg)] = 2.0;
    }
    let mut lift = stand.u;
    lift[a1.motor_map().v_index(3 + 2) - 6] -= 12.0;
    [
        ("stand", KnotCase { x: stand.x, mode: StanceSet::ALL4, u: stand.u }),
        ("two_foot", KnotCase { x: two, mode: StanceSet(0b1001), u: stand.u }),
        ("touchdown", KnotCase { x: touchdown, mode: StanceSet(0b1001), u: stand.u }),
        ("liftoff", KnotCase { x: stand.x, mode: StanceSet::ALL4, u: lift }),
    ]
}

/// A knot whose stance feet slide on the simulator's floor: the stand with every hip
/// abduction motor `hip_torque` N·m off its holding torque, which pushes the feet sideways
/// harder than friction holds them.
pub fn sliding_case(a1: &A1, stand: &Stand, hip_torque: f64) -> KnotCase {
    let mut u = stand.u;
    for leg in 0..robot::NUM_LEGS {
        u[a1.motor_map().v_index(3 * leg) - 6] += hip_torque;
    }
    KnotCase { x: stand.x, mode: StanceSet::ALL4, u }
}

/// A deterministic perturbation of realistic size: joint rates ±0.2 rad/s, base rates ±0.05,
/// torques ±2 N·m (positions unperturbed: a stance foot moved into or out of the ground is a
/// state the simulator corrects by its own position rule, not one the planner produces).
pub fn standard_perturbation(seed: f64) -> (StateTangent, Torques) {
    let mut dx = StateTangent::zeros();
    for i in 0..robot::NV {
        let s = ((i as f64 + 1.0) * 2.17 * seed).sin();
        dx[robot::NV + i] = if i < 6 { 0.05 * s } else { 0.2 * s };
    }
    let du = Torques::from_fn(|j, _| 2.0 * ((j as f64 + 0.5) * 1.31 * seed).cos());
    (dx, du)
}
