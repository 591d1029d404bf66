//! The perching planar quadcopter of Sec. V-D: friction, constraint surfaces, nonlinear guards
//! and resets, and an orientation on the circle.
//!
//! State (embedding, NX = 7) x = [y, z, cos θ, sin θ, ẏ, ż, θ̇]; tangent (NDX = 6)
//! δx = [δy, δz, δθ, δẏ, δż, δθ̇]; θ lives on the circle, so `difference` wraps angles and
//! every Jacobian is taken in δθ. Inputs u = [u₁, u₂] (left and right thrust).
//! Dynamics (eq. 44-45) with M = diag(m, m, I), Υ = [−sin θ(u₁+u₂), cos θ(u₁+u₂), w(u₂−u₁)/2],
//! gravity down (N = [0, mg, 0] in M q̈ + N = Υ; the printed −mg is a sign typo).
//! The edges p_L, p_R (eq. 46-47) touch the circle of radius 5: a_i = 25 − |p_i|² ≥ 0.
//! Modes: [`QuadMode::Flight`], [`QuadMode::LeftContact`], [`QuadMode::RightContact`] (one edge
//! sliding on the circle with Coulomb friction λ_t = μ λ_n opposing the edge's sliding
//! velocity), and [`QuadMode::Latched`] (both edges touching: the latch fixes the body, q̇ = 0).
//! Impacts are plastic on the touching edge's constraint (frictionless impulse); lift-off when
//! the edge's normal force λ_n reaches 0 (identity reset); latching zeroes the velocity.

use crate::cost::TangentEffortCost;
use crate::dual::{Dual, Real};
use crate::solver::{Solver, SolverSettings};
use crate::system::*;
use crate::TransitionLinearization;

/// Modes of the perching quadcopter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum QuadMode {
    /// No contact.
    Flight,
    /// Left edge sliding on the surface.
    LeftContact,
    /// Right edge sliding on the surface.
    RightContact,
    /// Both edges on the surface: latched, no motion.
    Latched,
}

/// Which edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Edge {
    Left,
    Right,
}

/// The quadcopter model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadcopter {
    /// Mass m [kg].
    pub mass: f64,
    /// Rotational inertia I [kg m²].
    pub inertia: f64,
    /// Width w [m].
    pub width: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Radius of the circular surface [m].
    pub radius: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
}

impl Default for Quadcopter {
    /// m = 1, I = 1, w = 0.25, g = 9.8, radius 5, μ = 0.3 (μ is not given in the paper).
    fn default() -> Self {
        Self { mass: 1.0, inertia: 1.0, width: 0.25, gravity: 9.8, radius: 5.0, friction: 0.3 }
    }
}

type D8 = Dual<8>;

/// Generalised coordinates and velocities [y, z, θ, ẏ, ż, θ̇] from the embedding state.
fn unpack(x: &State<7>) -> [f64; 6] {
    [x[0], x[1], x[3].atan2(x[2]), x[4], x[5], x[6]]
}

fn pack(q: &[f64; 6]) -> State<7> {
    State::<7>::from([q[0], q[1], q[2].cos(), q[2].sin(), q[3], q[4], q[5]])
}

impl Quadcopter {
    /// Edge position p, its Jacobian rows J (2×3) and the drift J̇q̇, for `edge`.
    fn edge<T: Real>(&self, e: Edge, s: &[T; 6]) -> ([T; 2], [[T; 3]; 2], [T; 2]) {
        let h = T::c(0.5 * self.width * if e == Edge::Left { -1.0 } else { 1.0 });
        let (c, sn) = (s[2].cos(), s[2].sin());
        let p = [s[0] + h * c, s[1] + h * sn];
        let j = [[T::c(1.0), T::c(0.0), -h * sn], [T::c(0.0), T::c(1.0), h * c]];
        let w2 = s[5] * s[5];
        let jd = [-h * c * w2, -h * sn * w2];
        (p, j, jd)
    }
    /// a_i = r² − |p_i|².
    fn gap<T: Real>(&self, e: Edge, s: &[T; 6]) -> T {
        let (p, _, _) = self.edge(e, s);
        T::c(self.radius * self.radius) - p[0] * p[0] - p[1] * p[1]
    }
    /// A_i = D_q a_i (1×3).
    fn constraint_row<T: Real>(&self, e: Edge, s: &[T; 6]) -> [T; 3] {
        let (p, j, _) = self.edge(e, s);
        let mut a = [T::c(0.0); 3];
        for (c, ac) in a.iter_mut().enumerate() {
            *ac = T::c(-2.0) * (p[0] * j[0][c] + p[1] * j[1][c]);
        }
        a
    }
    fn generalized_force<T: Real>(&self, s: &[T; 6], u: &[T; 2]) -> [T; 3] {
        let f = u[0] + u[1];
        let (c, sn) = (s[2].cos(), s[2].sin());
        [-sn * f, c * f - T::c(self.mass * self.gravity), T::c(0.5 * self.width) * (u[1] - u[0])]
    }
    fn minv(&self) -> [f64; 3] {
        [1.0 / self.mass, 1.0 / self.mass, 1.0 / self.inertia]
    }
    /// Normal force λ_n and accelerations with one edge in sliding contact.
    fn contact<T: Real>(&self, e: Edge, s: &[T; 6], u: &[T; 2]) -> (T, [T; 3]) {
        let (p, j, jd) = self.edge(e, s);
        let a = self.constraint_row(e, s);
        let qd = [s[3], s[4], s[5]];
        let v = [j[0][0] * qd[0] + j[0][1] * qd[1] + j[0][2] * qd[2], j[1][0] * qd[0] + j[1][1] * qd[1] + j[1][2] * qd[2]];
        // Ȧq̇ = −2|J q̇|² − 2 pᵀ J̇q̇.
        let adot_qd = T::c(-2.0) * (v[0] * v[0] + v[1] * v[1]) - T::c(2.0) * (p[0] * jd[0] + p[1] * jd[1]);
        let pn = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let t_hat = [-p[1] / pn, p[0] / pn];
        let vt = t_hat[0] * v[0] + t_hat[1] * v[1];
        let sign = if vt.re() > 0.0 { 1.0 } else if vt.re() < 0.0 { -1.0 } else { 0.0 };
        // W = A − sign·μ·2|p|·t̂ᵀJ: normal plus opposing friction, both scaled by λ_n.
        let mut w = a;
        for (c, wc) in w.iter_mut().enumerate() {
            *wc = a[c] - T::c(sign * self.friction * 2.0) * pn * (t_hat[0] * j[0][c] + t_hat[1] * j[1][c]);
        }
        let f = self.generalized_force(s, u);
        let mi = self.minv();
        let mut a_minv_f = T::c(0.0);
        let mut a_minv_w = T::c(0.0);
        for c in 0..3 {
            a_minv_f = a_minv_f + a[c] * T::c(mi[c]) * f[c];
            a_minv_w = a_minv_w + a[c] * T::c(mi[c]) * w[c];
        }
        let lambda = -(a_minv_f + adot_qd) / a_minv_w;
        let mut acc = [T::c(0.0); 3];
        for c in 0..3 {
            acc[c] = T::c(mi[c]) * (f[c] + w[c] * lambda);
        }
        (lambda, acc)
    }
    fn accel<T: Real>(&self, mode: QuadMode, s: &[T; 6], u: &[T; 2]) -> [T; 3] {
        match mode {
            QuadMode::Flight => {
                let f = self.generalized_force(s, u);
                let mi = self.minv();
                [f[0] * T::c(mi[0]), f[1] * T::c(mi[1]), f[2] * T::c(mi[2])]
            }
            QuadMode::LeftContact => self.contact(Edge::Left, s, u).1,
            QuadMode::RightContact => self.contact(Edge::Right, s, u).1,
            QuadMode::Latched => [T::c(0.0); 3],
        }
    }
    /// Plastic impact of `edge`: remove the velocity along M⁻¹Aᵀ.
    fn impact<T: Real>(&self, e: Edge, s: &[T; 6]) -> [T; 6] {
        let a = self.constraint_row(e, s);
        let mi = self.minv();
        let mut amq = T::c(0.0);
        let mut ama = T::c(0.0);
        for c in 0..3 {
            amq = amq + a[c] * s[3 + c];
            ama = ama + a[c] * T::c(mi[c]) * a[c];
        }
        let k = amq / ama;
        [s[0], s[1], s[2], s[3] - T::c(mi[0]) * a[0] * k, s[4] - T::c(mi[1]) * a[1] * k, s[5] - T::c(mi[2]) * a[2] * k]
    }
    fn guard_fn<T: Real>(&self, from: QuadMode, to: QuadMode, s: &[T; 6], u: &[T; 2]) -> T {
        match (from, to) {
            (QuadMode::Flight, QuadMode::LeftContact) | (QuadMode::RightContact, QuadMode::Latched) => self.gap(Edge::Left, s),
            (QuadMode::Flight, QuadMode::RightContact) | (QuadMode::LeftContact, QuadMode::Latched) => self.gap(Edge::Right, s),
            (QuadMode::LeftContact, QuadMode::Flight) => self.contact(Edge::Left, s, u).0,
            (QuadMode::RightContact, QuadMode::Flight) => self.contact(Edge::Right, s, u).0,
            _ => T::c(1.0),
        }
    }
    fn reset_fn<T: Real>(&self, from: QuadMode, to: QuadMode, s: &[T; 6]) -> [T; 6] {
        match to {
            QuadMode::LeftContact if from == QuadMode::Flight => self.impact(Edge::Left, s),
            QuadMode::RightContact if from == QuadMode::Flight => self.impact(Edge::Right, s),
            QuadMode::Latched => [s[0], s[1], s[2], T::c(0.0), T::c(0.0), T::c(0.0)],
            _ => *s,
        }
    }
    fn duals(x: &State<7>, u: &Input<2>) -> ([D8; 6], [D8; 2]) {
        let s = unpack(x);
        (std::array::from_fn(|i| D8::var(s[i], i)), [D8::var(u[0], 6), D8::var(u[1], 7)])
    }
    /// The edges' normal force in a contact mode (None otherwise), for plots.
    pub fn normal_force(&self, mode: QuadMode, x: &State<7>, u: &Input<2>) -> Option<f64> {
        let (s, uu) = (unpack(x), [u[0], u[1]]);
        match mode {
            QuadMode::LeftContact => Some(self.contact(Edge::Left, &s, &uu).0),
            QuadMode::RightContact => Some(self.contact(Edge::Right, &s, &uu).0),
            _ => None,
        }
    }
}

const FLIGHT_TO: [QuadMode; 2] = [QuadMode::LeftContact, QuadMode::RightContact];
const LEFT_TO: [QuadMode; 2] = [QuadMode::Flight, QuadMode::Latched];
const RIGHT_TO: [QuadMode; 2] = [QuadMode::Flight, QuadMode::Latched];
const LATCHED_TO: [QuadMode; 0] = [];

fn wrap(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI { w + 2.0 * std::f64::consts::PI } else { w }
}

impl HybridSystem<7, 6, 2> for Quadcopter {
    type Mode = QuadMode;
    type Data = ();
    fn create_data(&self) {}
    fn integrate(&self, x: &State<7>, dx: &Tangent<6>) -> State<7> {
        let (c, s) = (x[2], x[3]);
        let (cd, sd) = (dx[2].cos(), dx[2].sin());
        State::<7>::from([x[0] + dx[0], x[1] + dx[1], c * cd - s * sd, s * cd + c * sd, x[4] + dx[3], x[5] + dx[4], x[6] + dx[5]])
    }
    fn difference(&self, x0: &State<7>, x1: &State<7>) -> Tangent<6> {
        // Relative rotation angle atan2(c0 s1 − s0 c1, c0 c1 + s0 s1) ∈ (−π, π].
        let dth = (x0[2] * x1[3] - x0[3] * x1[2]).atan2(x0[2] * x1[2] + x0[3] * x1[3]);
        Tangent::<6>::from([x1[0] - x0[0], x1[1] - x0[1], dth, x1[4] - x0[4], x1[5] - x0[5], x1[6] - x0[6]])
    }
    fn transitions(&self, from: QuadMode) -> &[QuadMode] {
        match from {
            QuadMode::Flight => &FLIGHT_TO,
            QuadMode::LeftContact => &LEFT_TO,
            QuadMode::RightContact => &RIGHT_TO,
            QuadMode::Latched => &LATCHED_TO,
        }
    }
    fn flow(&self, _: &mut (), mode: QuadMode, _: f64, x: &State<7>, u: &Input<2>) -> Tangent<6> {
        let s = unpack(x);
        let a = self.accel(mode, &s, &[u[0], u[1]]);
        if mode == QuadMode::Latched {
            return Tangent::<6>::zeros();
        }
        Tangent::<6>::from([s[3], s[4], s[5], a[0], a[1], a[2]])
    }
    fn flow_jacobians(&self, _: &mut (), mode: QuadMode, _: f64, x: &State<7>, u: &Input<2>, fx: &mut TangentMatrix<6>, fu: &mut InputMatrix<6, 2>) {
        fx.fill(0.0);
        fu.fill(0.0);
        if mode == QuadMode::Latched {
            return;
        }
        let (sd, ud) = Self::duals(x, u);
        let a = self.accel(mode, &sd, &ud);
        for i in 0..3 {
            fx[(i, 3 + i)] = 1.0;
            for c in 0..6 {
                fx[(3 + i, c)] = a[i].eps[c];
            }
            for c in 0..2 {
                fu[(3 + i, c)] = a[i].eps[6 + c];
            }
        }
    }
    fn guard(&self, _: &mut (), from: QuadMode, to: QuadMode, _: f64, x: &State<7>, u: &Input<2>) -> f64 {
        self.guard_fn(from, to, &unpack(x), &[u[0], u[1]])
    }
    fn guard_jacobian(&self, _: &mut (), from: QuadMode, to: QuadMode, _: f64, x: &State<7>, u: &Input<2>) -> GuardJacobian<6, 2> {
        let (sd, ud) = Self::duals(x, u);
        let g = self.guard_fn(from, to, &sd, &ud);
        GuardJacobian { dx: Tangent::<6>::from_fn(|i, _| g.eps[i]), du: Input::<2>::new(g.eps[6], g.eps[7]), dt: 0.0 }
    }
    fn reset(&self, _: &mut (), from: QuadMode, to: QuadMode, _: f64, x: &State<7>, _: &Input<2>) -> State<7> {
        let r = self.reset_fn(from, to, &unpack(x));
        // Keep the embedding of the orientation exactly as it was (θ is unchanged by resets).
        let mut out = pack(&r);
        out[2] = x[2];
        out[3] = x[3];
        out
    }
    fn reset_jacobian(&self, _: &mut (), from: QuadMode, to: QuadMode, _: f64, x: &State<7>, u: &Input<2>) -> ResetJacobian<6, 2> {
        let (sd, _) = Self::duals(x, u);
        let r = self.reset_fn(from, to, &sd);
        ResetJacobian::state_only(TangentMatrix::<6>::from_fn(|i, j| r[i].eps[j]))
    }
}

/// Seed thrusts: combined 1.5 mg, dropped to 0.1 mg once latched (the paper's seed).
pub fn quadcopter_seed(sys: &Quadcopter, mode: QuadMode) -> Input<2> {
    let total = if mode == QuadMode::Latched { 0.1 } else { 1.5 } * sys.mass * sys.gravity;
    Input::<2>::new(0.5 * total, 0.5 * total)
}

/// The V-D problem. x₀ = [2, 2.5, −π/8, 4, 0, 0]; x_des = [5 cos(−π/12), 5 sin(−π/12),
/// −7π/12, 0, 0, 0] (the erratum: the printed second entry repeats cos); Δ = 2 ms; R = 0.01 I
/// per knot; Q_N = diag(1000 I₃, 0.1 I₃). Not given by the paper and chosen here: μ = 0.3,
/// N = 750 (1.5 s; the seed then touches with the right edge and latches, as in Fig. 7), and the cutoff |δJ| ≤ 0.5 (the paper's converged run reports δJ = 0.17).
pub fn quadcopter_problem(
    transition: TransitionLinearization,
) -> (Solver<Quadcopter, TangentEffortCost<Quadcopter, 7, 6, 2>, 7, 6, 2>, State<7>) {
    quadcopter_problem_with(transition, QUAD_HORIZON, 0.01)
}

/// Horizon of the V-D problem (knots of Δ = 2 ms).
pub const QUAD_HORIZON: usize = 750;

/// [`quadcopter_problem`] with another horizon `n` and per-knot input weight `r_knot`.
pub fn quadcopter_problem_with(
    transition: TransitionLinearization,
    n: usize,
    r_knot: f64,
) -> (Solver<Quadcopter, TangentEffortCost<Quadcopter, 7, 6, 2>, 7, 6, 2>, State<7>) {
    let sys = Quadcopter::default();
    let pi = std::f64::consts::PI;
    let st = SolverSettings { transition, convergence_tol: 0.5, max_iterations: 300, ..Default::default() };
    let mut q = nalgebra::SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        q[(i, i)] = 1000.0;
        q[(i + 3, i + 3)] = 0.1;
    }
    let cost = TangentEffortCost {
        system: sys,
        r: nalgebra::Matrix2::identity() * r_knot,
        q_terminal: q,
        x_des: pack(&[5.0 * (-pi / 12.0).cos(), 5.0 * (-pi / 12.0).sin(), -7.0 * pi / 12.0, 0.0, 0.0, 0.0]),
    };
    let solver = Solver::new(sys, cost, st, 0.0, 0.002, n, QuadMode::Flight).expect("valid V-D problem");
    (solver, pack(&[2.0, 2.5, -pi / 8.0, 4.0, 0.0, 0.0]))
}

/// Builds an embedding state from [y, z, θ, ẏ, ż, θ̇].
pub fn quad_state(q: [f64; 6]) -> State<7> {
    pack(&q)
}

/// [y, z, θ, ẏ, ż, θ̇] of an embedding state, θ wrapped to (−π, π].
pub fn quad_coordinates(x: &State<7>) -> [f64; 6] {
    let mut s = unpack(x);
    s[2] = wrap(s[2]);
    s
}
