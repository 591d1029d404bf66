//! The ball dropping on a spring-damper ground of Sec. V-B.
//!
//! State x = [z, ż], input u = vertical force. Modes: [`SpringMode::Aerial`] (1, free flight),
//! [`SpringMode::Compression`] (2, spring-damper force −kz − dż while penetrating with ż < 0)
//! and [`SpringMode::Release`] (3, spring only, −kz). Guards (positive inside the domain):
//! g₁₂ = z, g₂₃ = −ż (the paper's ż, sign chosen so that the guard is positive in mode 2),
//! g₃₁ = −z. Every reset is the identity, but Ξ₁₂ ≠ I because the damping force jumps at
//! touchdown.

use crate::solver::{Solver, SolverSettings};
use crate::system::*;
use crate::{InputEffortCost, TransitionLinearization};

/// The three modes of the spring-damper ball.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum SpringMode {
    /// Mode 1: in the air.
    Aerial,
    /// Mode 2: penetrating, spring and damper.
    Compression,
    /// Mode 3: releasing, spring only.
    Release,
}

/// The spring-damper ball model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpringBall {
    /// Mass m [kg].
    pub mass: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Ground stiffness k [N/m].
    pub stiffness: f64,
    /// Ground damping d [N s/m].
    pub damping: f64,
}

impl Default for SpringBall {
    /// m = 1, g = 9.8, k = 100, d = 5.
    fn default() -> Self {
        Self { mass: 1.0, gravity: 9.8, stiffness: 100.0, damping: 5.0 }
    }
}

const A_TO: [SpringMode; 1] = [SpringMode::Compression];
const C_TO: [SpringMode; 1] = [SpringMode::Release];
const R_TO: [SpringMode; 1] = [SpringMode::Aerial];

impl HybridSystem<2, 2, 1> for SpringBall {
    type Mode = SpringMode;
    type Data = ();
    fn create_data(&self) {}
    fn integrate(&self, x: &State<2>, dx: &Tangent<2>) -> State<2> {
        x + dx
    }
    fn difference(&self, x0: &State<2>, x1: &State<2>) -> Tangent<2> {
        x1 - x0
    }
    fn transitions(&self, from: SpringMode) -> &[SpringMode] {
        match from {
            SpringMode::Aerial => &A_TO,
            SpringMode::Compression => &C_TO,
            SpringMode::Release => &R_TO,
        }
    }
    fn flow(&self, _: &mut (), mode: SpringMode, _: f64, x: &State<2>, u: &Input<1>) -> Tangent<2> {
        let ground = match mode {
            SpringMode::Aerial => 0.0,
            SpringMode::Compression => -self.stiffness * x[0] - self.damping * x[1],
            SpringMode::Release => -self.stiffness * x[0],
        };
        Tangent::<2>::new(x[1], (u[0] - self.mass * self.gravity + ground) / self.mass)
    }
    fn flow_jacobians(&self, _: &mut (), mode: SpringMode, _: f64, _: &State<2>, _: &Input<1>, fx: &mut TangentMatrix<2>, fu: &mut InputMatrix<2, 1>) {
        let (kz, dz) = match mode {
            SpringMode::Aerial => (0.0, 0.0),
            SpringMode::Compression => (-self.stiffness, -self.damping),
            SpringMode::Release => (-self.stiffness, 0.0),
        };
        *fx = TangentMatrix::<2>::new(0.0, 1.0, kz / self.mass, dz / self.mass);
        *fu = InputMatrix::<2, 1>::new(0.0, 1.0 / self.mass);
    }
    fn guard(&self, _: &mut (), from: SpringMode, _: SpringMode, _: f64, x: &State<2>, _: &Input<1>) -> f64 {
        match from {
            SpringMode::Aerial => x[0],
            SpringMode::Compression => -x[1],
            SpringMode::Release => -x[0],
        }
    }
    fn guard_jacobian(&self, _: &mut (), from: SpringMode, _: SpringMode, _: f64, _: &State<2>, _: &Input<1>) -> GuardJacobian<2, 1> {
        GuardJacobian::state_only(match from {
            SpringMode::Aerial => Tangent::<2>::new(1.0, 0.0),
            SpringMode::Compression => Tangent::<2>::new(0.0, -1.0),
            SpringMode::Release => Tangent::<2>::new(-1.0, 0.0),
        })
    }
    fn reset(&self, _: &mut (), _: SpringMode, _: SpringMode, _: f64, x: &State<2>, _: &Input<1>) -> State<2> {
        *x
    }
    fn reset_jacobian(&self, _: &mut (), _: SpringMode, _: SpringMode, _: f64, _: &State<2>, _: &Input<1>) -> ResetJacobian<2, 1> {
        ResetJacobian::identity()
    }
}

/// The V-B problem: x₀ = [3, −2] in the air, x_des = [1, 0], R = 10⁻⁴ per knot (the same
/// per-knot reading as Table I at Δ = 1 ms), Q_N = 100 I, N = 1000, Δ = 1 ms, zero seed.
/// `transition` selects Ξ or D_xR; the convergence cutoff is |δJ| ≤ 10⁻⁴ (the paper reports
/// δJ = 1.7×10⁻⁴ for Ξ and 10⁻³ for D_xR without stating a cutoff).
pub fn spring_damper_problem(
    transition: TransitionLinearization,
) -> (Solver<SpringBall, InputEffortCost<2, 1>, 2, 2, 1>, State<2>, Vec<Input<1>>) {
    let st = SolverSettings { transition, convergence_tol: 1e-4, max_iterations: 300, ..Default::default() };
    let cost = InputEffortCost {
        r: nalgebra::Matrix1::new(1e-4),
        q_terminal: nalgebra::Matrix2::identity() * 100.0,
        x_des: State::<2>::new(1.0, 0.0),
        per_transition: 0.0,
    };
    let n = 1000;
    let solver = Solver::new(SpringBall::default(), cost, st, 0.0, 0.001, n, SpringMode::Aerial).expect("valid V-B problem");
    (solver, State::<2>::new(3.0, -2.0), vec![Input::<1>::zeros(); n])
}
