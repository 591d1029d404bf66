//! The ball dropped inside a circular tube with plastic impacts and constrained sliding
//! (Sec. V-C).
//!
//! State x = [y, z, ẏ, ż], input u = [u_y, u_z] (forces on the configuration). The surface is
//! a(q) = r² − y² − z² ≥ 0 (inside the circle of radius r = 2). Mode
//! [`SurfaceMode::Free`] (1) is ballistic; mode [`SurfaceMode::Sliding`] (2) solves eq. 40-41,
//! M q̈ = Υ − N + Aᵀλ, A q̈ + Ȧ q̇ = 0 with A = D_q a, for the constraint force λ. Two sign
//! conventions differ from the printed paper and are stated here: gravity points down
//! (N = [0, mg]ᵀ in M q̈ + N = Υ; the printed −mg would make the ball fall up), and λ is
//! signed so that λ > 0 pushes the ball into the domain, which makes the paper's lift-off
//! guard g₂₁ = λ positive in contact. The impact reset is plastic (the normal velocity is
//! removed), the lift-off reset the identity. Jacobians come from dual numbers.

use crate::dual::{Dual, Real};
use crate::solver::{Solver, SolverSettings};
use crate::system::*;
use crate::{InputEffortCost, TransitionLinearization};

/// The two modes of the curved-surface ball.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum SurfaceMode {
    /// Mode 1: unconstrained flight.
    Free,
    /// Mode 2: sliding on the surface a(q) = 0.
    Sliding,
}

/// The curved-surface ball model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvedSurface {
    /// Mass m [kg].
    pub mass: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Radius r of the circular surface [m].
    pub radius: f64,
}

impl Default for CurvedSurface {
    /// m = 1, g = 9.8, r = 2.
    fn default() -> Self {
        Self { mass: 1.0, gravity: 9.8, radius: 2.0 }
    }
}

type D6 = Dual<6>;

impl CurvedSurface {
    /// The constraint force λ of the sliding mode (positive: pushing into the domain).
    pub fn lambda<T: Real>(&self, x: &[T; 4], u: &[T; 2]) -> T {
        let m = T::c(self.mass);
        let (y, z, vy, vz) = (x[0], x[1], x[2], x[3]);
        let q2 = y * y + z * z;
        // λ = m/(2|q|²)·(qᵀ(u/m + g⃗) + |q̇|²), from A = −2qᵀ and Ȧq̇ = −2|q̇|².
        let qa = y * (u[0] / m) + z * (u[1] / m - T::c(self.gravity));
        m / (T::c(2.0) * q2) * (qa + vy * vy + vz * vz)
    }
    /// Accelerations q̈ in `mode`.
    pub fn accel<T: Real>(&self, mode: SurfaceMode, x: &[T; 4], u: &[T; 2]) -> [T; 2] {
        let m = T::c(self.mass);
        let free = [u[0] / m, u[1] / m - T::c(self.gravity)];
        match mode {
            SurfaceMode::Free => free,
            SurfaceMode::Sliding => {
                let l = self.lambda(x, u);
                let k = T::c(2.0) * l / m;
                [free[0] - k * x[0], free[1] - k * x[1]]
            }
        }
    }
    fn plastic<T: Real>(&self, x: &[T; 4]) -> [T; 4] {
        let q2 = x[0] * x[0] + x[1] * x[1];
        let vn = (x[0] * x[2] + x[1] * x[3]) / q2;
        [x[0], x[1], x[2] - vn * x[0], x[3] - vn * x[1]]
    }
    fn duals(x: &State<4>, u: &Input<2>) -> ([D6; 4], [D6; 2]) {
        ([D6::var(x[0], 0), D6::var(x[1], 1), D6::var(x[2], 2), D6::var(x[3], 3)], [D6::var(u[0], 4), D6::var(u[1], 5)])
    }
}

const FREE_TO: [SurfaceMode; 1] = [SurfaceMode::Sliding];
const SLIDE_TO: [SurfaceMode; 1] = [SurfaceMode::Free];

impl HybridSystem<4, 4, 2> for CurvedSurface {
    type Mode = SurfaceMode;
    type Data = ();
    fn create_data(&self) {}
    fn integrate(&self, x: &State<4>, dx: &Tangent<4>) -> State<4> {
        x + dx
    }
    fn difference(&self, x0: &State<4>, x1: &State<4>) -> Tangent<4> {
        x1 - x0
    }
    fn transitions(&self, from: SurfaceMode) -> &[SurfaceMode] {
        match from {
            SurfaceMode::Free => &FREE_TO,
            SurfaceMode::Sliding => &SLIDE_TO,
        }
    }
    fn flow(&self, _: &mut (), mode: SurfaceMode, _: f64, x: &State<4>, u: &Input<2>) -> Tangent<4> {
        let a = self.accel(mode, &[x[0], x[1], x[2], x[3]], &[u[0], u[1]]);
        Tangent::<4>::new(x[2], x[3], a[0], a[1])
    }
    fn flow_jacobians(&self, _: &mut (), mode: SurfaceMode, _: f64, x: &State<4>, u: &Input<2>, fx: &mut TangentMatrix<4>, fu: &mut InputMatrix<4, 2>) {
        let (xd, ud) = Self::duals(x, u);
        let a = self.accel(mode, &xd, &ud);
        fx.fill(0.0);
        fu.fill(0.0);
        fx[(0, 2)] = 1.0;
        fx[(1, 3)] = 1.0;
        for r in 0..2 {
            for c in 0..4 {
                fx[(2 + r, c)] = a[r].eps[c];
            }
            for c in 0..2 {
                fu[(2 + r, c)] = a[r].eps[4 + c];
            }
        }
    }
    fn guard(&self, _: &mut (), from: SurfaceMode, _: SurfaceMode, _: f64, x: &State<4>, u: &Input<2>) -> f64 {
        match from {
            SurfaceMode::Free => self.radius * self.radius - x[0] * x[0] - x[1] * x[1],
            SurfaceMode::Sliding => self.lambda(&[x[0], x[1], x[2], x[3]], &[u[0], u[1]]),
        }
    }
    fn guard_jacobian(&self, _: &mut (), from: SurfaceMode, _: SurfaceMode, _: f64, x: &State<4>, u: &Input<2>) -> GuardJacobian<4, 2> {
        match from {
            SurfaceMode::Free => GuardJacobian::state_only(Tangent::<4>::new(-2.0 * x[0], -2.0 * x[1], 0.0, 0.0)),
            SurfaceMode::Sliding => {
                let (xd, ud) = Self::duals(x, u);
                let l = self.lambda(&xd, &ud);
                GuardJacobian { dx: Tangent::<4>::new(l.eps[0], l.eps[1], l.eps[2], l.eps[3]), du: Input::<2>::new(l.eps[4], l.eps[5]), dt: 0.0 }
            }
        }
    }
    fn reset(&self, _: &mut (), from: SurfaceMode, _: SurfaceMode, _: f64, x: &State<4>, _: &Input<2>) -> State<4> {
        match from {
            SurfaceMode::Free => State::<4>::from(self.plastic(&[x[0], x[1], x[2], x[3]])),
            SurfaceMode::Sliding => *x,
        }
    }
    fn reset_jacobian(&self, _: &mut (), from: SurfaceMode, _: SurfaceMode, _: f64, x: &State<4>, u: &Input<2>) -> ResetJacobian<4, 2> {
        match from {
            SurfaceMode::Free => {
                let (xd, _) = Self::duals(x, u);
                let r = self.plastic(&xd);
                ResetJacobian::state_only(TangentMatrix::<4>::from_fn(|i, j| r[i].eps[j]))
            }
            SurfaceMode::Sliding => ResetJacobian::identity(),
        }
    }
}

/// Knots of the seed's lift-off pulse (u_z = 2mg on [start, end)).
pub const SEED_PULSE: (usize, usize) = (550, 600);

/// The V-C problem. The paper prints only x₀ = [1, 0]; we choose x₀ = [1, 0, 1, −1] (moving
/// down and to the right). x_des = [−√3, −1, 0, 0], R = 10⁻⁴ I per knot, Q_N = 100 I,
/// N = 1000, Δ = 1 ms, |δJ| ≤ 10⁻³. Seed: zero input except u_z = 2mg on the knots
/// [`SEED_PULSE`], while the ball slides, which lifts it off the surface for a moment.
pub fn curved_surface_problem(
    transition: TransitionLinearization,
) -> (Solver<CurvedSurface, InputEffortCost<4, 2>, 4, 4, 2>, State<4>, Vec<Input<2>>) {
    let sys = CurvedSurface::default();
    let st = SolverSettings { transition, convergence_tol: 1e-3, max_iterations: 300, ..Default::default() };
    let cost = InputEffortCost {
        r: nalgebra::Matrix2::identity() * 1e-4,
        q_terminal: nalgebra::Matrix4::identity() * 100.0,
        x_des: State::<4>::new(-(3.0f64.sqrt()), -1.0, 0.0, 0.0),
        per_transition: 0.0,
    };
    let n = 1000;
    let seed = (0..n)
        .map(|k| if (SEED_PULSE.0..SEED_PULSE.1).contains(&k) { Input::<2>::new(0.0, 2.0 * sys.mass * sys.gravity) } else { Input::<2>::zeros() })
        .collect();
    let solver = Solver::new(sys, cost, st, 0.0, 0.001, n, SurfaceMode::Free).expect("valid V-C problem");
    (solver, State::<4>::new(1.0, 0.0, 1.0, -1.0), seed)
}
