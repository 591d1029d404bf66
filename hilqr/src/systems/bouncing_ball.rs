//! The elastic bouncing ball of Sec. V-A (Table I).
//!
//! State x = [z, ż] (height, vertical velocity), input u = vertical force. Mode
//! [`BallMode::Falling`] (1, ż < 0) and [`BallMode::Rising`] (2, ż ≥ 0) share the flow
//! F = [ż, (u − mg)/m] (eq. 42). Falling → Rising at impact, g₁₂ = z, with the elastic reset
//! R₁₂ = [z, −e ż]; Rising → Falling at the apex, g₂₁ = ż, with the identity reset. The
//! analytic saltation matrix of eq. 43 is provided as an override (and tested against the
//! generic one).

use crate::solver::{ExtensionRule, Solver, SolverSettings};
use crate::system::*;
use crate::{InputEffortCost, TransitionLinearization};

/// The two modes of the bouncing ball.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum BallMode {
    /// Mode 1: ż < 0.
    Falling,
    /// Mode 2: ż ≥ 0.
    Rising,
}

/// The bouncing ball model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BouncingBall {
    /// Mass m [kg].
    pub mass: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Coefficient of restitution e.
    pub restitution: f64,
    /// Use the analytic eq. 43 instead of the generic eq. 1 (they agree; see the tests).
    pub analytic_saltation: bool,
}

impl Default for BouncingBall {
    /// m = 1, g = 9.8, e = 0.75 (the authors' public example), generic saltation.
    fn default() -> Self {
        Self { mass: 1.0, gravity: 9.8, restitution: 0.75, analytic_saltation: false }
    }
}

impl BouncingBall {
    /// The analytic saltation matrix of eq. 43 for the impact at (x⁻, u).
    pub fn impact_saltation(&self, x_minus: &State<2>, u: &Input<1>) -> TangentMatrix<2> {
        let e = self.restitution;
        let a = (u[0] - self.mass * self.gravity) / self.mass;
        TangentMatrix::<2>::new(-e, 0.0, (e + 1.0) * a / x_minus[1], -e)
    }
    fn accel(&self, u: &Input<1>) -> f64 {
        (u[0] - self.mass * self.gravity) / self.mass
    }
}

const FALL_TO: [BallMode; 1] = [BallMode::Rising];
const RISE_TO: [BallMode; 1] = [BallMode::Falling];

impl HybridSystem<2, 2, 1> for BouncingBall {
    type Mode = BallMode;
    type Data = ();
    fn create_data(&self) {}
    fn integrate(&self, x: &State<2>, dx: &Tangent<2>) -> State<2> {
        x + dx
    }
    fn difference(&self, x0: &State<2>, x1: &State<2>) -> Tangent<2> {
        x1 - x0
    }
    fn transitions(&self, from: BallMode) -> &[BallMode] {
        match from {
            BallMode::Falling => &FALL_TO,
            BallMode::Rising => &RISE_TO,
        }
    }
    fn flow(&self, _: &mut (), _: BallMode, _: f64, x: &State<2>, u: &Input<1>) -> Tangent<2> {
        Tangent::<2>::new(x[1], self.accel(u))
    }
    fn flow_jacobians(&self, _: &mut (), _: BallMode, _: f64, _: &State<2>, _: &Input<1>, fx: &mut TangentMatrix<2>, fu: &mut InputMatrix<2, 1>) {
        *fx = TangentMatrix::<2>::new(0.0, 1.0, 0.0, 0.0);
        *fu = InputMatrix::<2, 1>::new(0.0, 1.0 / self.mass);
    }
    fn guard(&self, _: &mut (), from: BallMode, _: BallMode, _: f64, x: &State<2>, _: &Input<1>) -> f64 {
        match from {
            BallMode::Falling => x[0],
            BallMode::Rising => x[1],
        }
    }
    fn guard_jacobian(&self, _: &mut (), from: BallMode, _: BallMode, _: f64, _: &State<2>, _: &Input<1>) -> GuardJacobian<2, 1> {
        match from {
            BallMode::Falling => GuardJacobian::state_only(Tangent::<2>::new(1.0, 0.0)),
            BallMode::Rising => GuardJacobian::state_only(Tangent::<2>::new(0.0, 1.0)),
        }
    }
    fn reset(&self, _: &mut (), from: BallMode, _: BallMode, _: f64, x: &State<2>, _: &Input<1>) -> State<2> {
        match from {
            BallMode::Falling => State::<2>::new(x[0], -self.restitution * x[1]),
            BallMode::Rising => *x,
        }
    }
    fn reset_jacobian(&self, _: &mut (), from: BallMode, _: BallMode, _: f64, _: &State<2>, _: &Input<1>) -> ResetJacobian<2, 1> {
        match from {
            BallMode::Falling => ResetJacobian::state_only(TangentMatrix::<2>::new(1.0, 0.0, 0.0, -self.restitution)),
            BallMode::Rising => ResetJacobian::identity(),
        }
    }
    fn saltation_override(&self, _: &mut (), from: BallMode, _: BallMode, _: f64, x: &State<2>, u: &Input<1>) -> Option<TangentMatrix<2>> {
        match (self.analytic_saltation, from) {
            (true, BallMode::Falling) => Some(self.impact_saltation(x, u)),
            (true, BallMode::Rising) => Some(TangentMatrix::<2>::identity()),
            _ => None,
        }
    }
    fn exact_flow(
        &self,
        _: &mut (),
        _: BallMode,
        _: f64,
        x: &State<2>,
        u: &Input<1>,
        h: f64,
        jac: Option<(&mut TangentMatrix<2>, &mut InputMatrix<2, 1>)>,
    ) -> Option<State<2>> {
        let a = self.accel(u);
        if let Some((ja, jb)) = jac {
            *ja = TangentMatrix::<2>::new(1.0, h, 0.0, 1.0);
            *jb = InputMatrix::<2, 1>::new(0.5 * h * h / self.mass, h / self.mass);
        }
        Some(State::<2>::new(x[0] + x[1] * h + 0.5 * a * h * h, x[1] + a * h))
    }
}

/// The method column of Table I.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Table1Method {
    /// Ξ-iLQR with reference extensions (by segment).
    Xi,
    /// D_xR-iLQR with reference extensions.
    ResetJacobian,
    /// Ξ-iLQR without reference extensions ("No Ext.").
    NoExtension,
}

impl Table1Method {
    /// "xi", "dxr" or "noext".
    pub fn key(self) -> &'static str {
        match self {
            Self::Xi => "xi",
            Self::ResetJacobian => "dxr",
            Self::NoExtension => "noext",
        }
    }
}

/// Table I problem data.
///
/// * N = 1000; Δ = 1 ms, except Δ = 4 ms for the rows whose optimum has 3 bounces;
/// * x₀ = [4, 0] falling; x_des = [3, 0] (optimum 0 bounces) or [1, 0] (1 or 3 bounces);
/// * Q_N = 100 I; per-knot input weight R = 0.5·Δ, i.e. the paper's R = 5×10⁻⁷/Δ read with
///   Δ = 1 ms and the sum taken as a Riemann sum of ½∫u²dt (R = 5×10⁻⁴ at 1 ms, 2×10⁻³ at
///   4 ms) — the convention that reproduces the 3-bounce rows (see TABLES.md);
/// * |δJ| ≤ 0.05.
pub fn table1_settings(optimal: u8, method: Table1Method) -> (f64, f64, SolverSettings) {
    let dt = if optimal == 3 { 0.004 } else { 0.001 };
    let mut st = SolverSettings { convergence_tol: 0.05, max_iterations: 300, ..Default::default() };
    match method {
        Table1Method::Xi => {}
        Table1Method::ResetJacobian => st.transition = TransitionLinearization::ResetJacobian,
        Table1Method::NoExtension => st.extension = ExtensionRule::None,
    }
    (dt, 0.5 * dt, st)
}

/// The constant seed force that gives `bounces` bounces over the row's horizon
/// (m = 1, g = 9.8, e = 0.75): hover (9.8 N) for 0; free fall (0) for 1 at Δ = 1 ms;
/// −60 N for 3 at Δ = 1 ms; at Δ = 4 ms 7 N for 1 and free fall for 3.
pub fn table1_seed_force(optimal: u8, bounces: u8) -> f64 {
    match (optimal == 3, bounces) {
        (_, 0) => 9.8,
        (false, 1) => 0.0,
        (false, _) => -60.0,
        (true, 1) => 7.0,
        (true, _) => 0.0,
    }
}

/// Builds the Table I solver for (optimal bounces, seeded bounces, method); returns the
/// solver, x₀ and the seed inputs.
pub fn table1_problem(
    optimal: u8,
    seed: u8,
    method: Table1Method,
) -> (Solver<BouncingBall, InputEffortCost<2, 1>, 2, 2, 1>, State<2>, Vec<Input<1>>) {
    let (dt, r, st) = table1_settings(optimal, method);
    let n = 1000;
    let x_des = if optimal == 0 { State::<2>::new(3.0, 0.0) } else { State::<2>::new(1.0, 0.0) };
    let cost = InputEffortCost {
        r: nalgebra::Matrix1::new(r),
        q_terminal: nalgebra::Matrix2::identity() * 100.0,
        x_des,
        per_transition: 0.0,
    };
    let solver = Solver::new(BouncingBall::default(), cost, st, 0.0, dt, n, BallMode::Falling).expect("valid Table I problem");
    let seed_u = vec![Input::<1>::new(table1_seed_force(optimal, seed)); n];
    (solver, State::<2>::new(4.0, 0.0), seed_u)
}
