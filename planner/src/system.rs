//! The A1 as a `hilqr::HybridSystem<37, 36, 12>` (paper Def. 1, Sec. IV-C).
//!
//! - **State** x = (q, v) in the model layout ([`dynamics::chart`]): q = [p, quaternion xyzw,
//!   12 joints], v = [base linear, base angular (base frame), 12 joint rates], joints in the
//!   model's order. **Input** u = the 12 joint torques τ[6..18] (model order).
//! - **Modes** are stance sets ([`StanceSet`], bit i = SDK leg i). Γ: every mode has four
//!   outgoing edges, each toggling one foot.
//! - **Flow** of mode S: F_S(x, u) = (v, q̈_S) from the stance dynamics (eq. 40-41).
//! - **Guards**: touchdown of foot i: its height above the ground; liftoff: its normal force
//!   λ_z,i under the stance dynamics of S (positive while the foot pushes).
//! - **Resets**: touchdown: the plastic impact map into S ∪ {i}; liftoff: the identity.
//! - **Saltation** ([`HybridSystem::saltation_override`]) for any mask change, since a
//!   time-stepping rollout reports several feet changing in one substep as one transition:
//!   liftoffs first (each Ξ of eq. 1 where the force decreases transversally, the identity
//!   otherwise: q̈ is continuous where λ = 0), then the touchdowns one by one in increasing
//!   leg index (IV-C). A touchdown whose foot approaches slower than
//!   [`A1Settings::grazing_speed`] uses its reset Jacobian D_xR instead (Ξ ∝ 1/(J_z v⁻) is
//!   undefined at grazing and explodes near it).
//! - **Discrete step** ([`HybridSystem::exact_flow`]): see [`crate::step`].
//!
//! Model errors (a singular stance KKT, a zero quaternion) surface as non-finite values, which
//! the solver reports as a numerical failure; nothing here panics on data.

use crate::step::{self, StepModel};
use dynamics::chart::{difference_state, integrate_state, integrate_state_jacobians, SdkChart, State, StateTangent};
use dynamics::hybrid::{flow_jacobians, liftoff_saltation, simultaneous_touchdown_saltation};
use dynamics::{
    foot_jacobians, impact_map, impact_map_derivatives, stance_dynamics, stance_dynamics_derivatives, Data, DynamicsError, Model, MotorMap, StanceSet,
};
use hilqr::system::{GuardJacobian, InputMatrix, ResetJacobian, TangentMatrix};
use hilqr::HybridSystem;
use nalgebra::{DVector, SVector};
use robot::{NDX, NQ, NUM_LEGS, NUM_MOTORS, NV, NX};
use std::sync::Arc;

/// Input of the A1 system: joint torques, model order.
pub type Torques = SVector<f64, NUM_MOTORS>;

/// Tunable choices of the A1 hybrid model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct A1Settings {
    /// A touchdown whose foot approaches the ground slower than this (m/s) is mapped with its
    /// reset Jacobian instead of Ξ. Default 0.05 m/s (planner.md R1).
    pub grazing_speed: f64,
    /// The discrete step the backward pass linearises (`exact_flow`). Default
    /// [`StepModel::ProjectedTrapezoid`], chosen from the one-knot prediction errors against
    /// the simulator (crate README).
    pub step: StepModel,
    /// Whether the projected steps let a stance foot slide where its sticking impulse leaves
    /// the friction cone. Default [`FootSlip::Sticking`] here; a problem sets it (and μ) from
    /// its settings and rollout plant ([`crate::ProblemSettings::foot_slip`]).
    pub foot_slip: FootSlip,
    /// The friction coefficient μ of the model's feet (used when they may slide). Default the
    /// simulator's.
    pub friction: f64,
}

/// How the model's stance feet meet friction (the projected steps; the touchdown reset and
/// the liftoff guard stay the sticking ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FootSlip {
    /// Every stance foot stops whatever the friction it takes (the plastic impact map).
    Sticking,
    /// A foot outside the cone slides with its friction on the cone, free across its slip
    /// direction ([`dynamics::SlideRows::Normal`]).
    Free,
    /// A foot outside the cone slides along its friction direction only
    /// ([`dynamics::SlideRows::NormalAndLateral`]).
    AlongFriction,
    /// As [`FootSlip::Free`], linearised with the friction turning with the slip
    /// ([`dynamics::SlideRows::Coulomb`]).
    Coulomb,
}

impl Default for A1Settings {
    fn default() -> Self {
        Self { grazing_speed: 0.05, step: StepModel::ProjectedTrapezoid, foot_slip: FootSlip::Sticking, friction: sim::ContactParams::default().friction }
    }
}

impl A1Settings {
    /// The stance contact of the projected steps.
    pub fn foot_contact(&self) -> step::FootContact {
        use dynamics::SlideRows;
        match self.foot_slip {
            FootSlip::Sticking => step::FootContact::Sticking,
            FootSlip::Free => step::FootContact::Coulomb { friction: self.friction, rows: SlideRows::Normal },
            FootSlip::AlongFriction => step::FootContact::Coulomb { friction: self.friction, rows: SlideRows::NormalAndLateral },
            FootSlip::Coulomb => step::FootContact::Coulomb { friction: self.friction, rows: SlideRows::Coulomb },
        }
    }
}

/// The A1 hybrid system: an immutable model shared by every worker (see the module docs).
#[derive(Clone)]
pub struct A1 {
    model: Arc<Model>,
    map: MotorMap,
    chart: SdkChart,
    transitions: [[StanceSet; NUM_LEGS]; 16],
    /// Settings.
    pub settings: A1Settings,
}

/// Per-worker scratch of [`A1`]: the rigid-body `Data` and (q, v, τ) buffers in its layout.
pub struct A1Data {
    /// The dynamics scratch.
    pub dynamics: Data,
    q: DVector<f64>,
    v: DVector<f64>,
    tau: DVector<f64>,
    spare: DVector<f64>,
}

impl A1Data {
    /// Loads x and u into the model-layout buffers (τ's base rows stay zero).
    pub(crate) fn load(&mut self, x: &State, u: &Torques) {
        self.q.copy_from_slice(&x.as_slice()[..NQ]);
        self.v.copy_from_slice(&x.as_slice()[NQ..]);
        self.tau.rows_mut(6, NUM_MOTORS).copy_from(u);
    }
    /// The buffers (q, v, τ), the dynamics data and a spare nv buffer, borrowed together.
    pub(crate) fn parts_with_scratch(&mut self) -> (&DVector<f64>, &DVector<f64>, &DVector<f64>, &mut Data, &mut DVector<f64>) {
        (&self.q, &self.v, &self.tau, &mut self.dynamics, &mut self.spare)
    }
}

impl A1 {
    /// The A1 of `model` with default settings.
    pub fn new(model: Arc<Model>) -> Result<Self, dynamics::ModelError> {
        let map = MotorMap::new(&model)?;
        let chart = SdkChart::new(&map);
        let transitions = std::array::from_fn(|m| std::array::from_fn(|i| StanceSet(m as u32 ^ (1 << i))));
        Ok(Self { model, map, chart, transitions, settings: A1Settings::default() })
    }

    /// The shipped A1 model.
    pub fn a1() -> Result<Self, dynamics::ModelError> {
        Self::new(Arc::new(Model::a1()?))
    }

    /// The rigid-body model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }
    /// The motor map (SDK ↔ model joints).
    pub fn motor_map(&self) -> &MotorMap {
        &self.map
    }
    /// The SDK chart.
    pub fn chart(&self) -> &SdkChart {
        &self.chart
    }

    /// Contact forces (world, 3 per SDK leg) of `mode`'s stance dynamics at (x, u).
    pub fn contact_forces(&self, data: &mut A1Data, mode: StanceSet, x: &State, u: &Torques) -> Result<[f64; 3 * NUM_LEGS], DynamicsError> {
        data.load(x, u);
        let s = stance_dynamics(&self.model, &mut data.dynamics, &data.q, &data.v, &data.tau, mode)?;
        Ok(std::array::from_fn(|i| s.force[i]))
    }

    /// The one foot that a Γ edge toggles, and whether it touches down.
    fn edge(from: StanceSet, to: StanceSet) -> (usize, bool) {
        let changed = from.0 ^ to.0;
        (changed.trailing_zeros().min(NUM_LEGS as u32 - 1) as usize, to.0 & changed != 0)
    }

    fn nan_state() -> State {
        State::from_element(f64::NAN)
    }

    /// Ξ for an arbitrary mask change (see the module docs), or an error from the model.
    fn mask_change_saltation(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, x: &State, u: &Torques) -> Result<TangentMatrix<NDX>, DynamicsError> {
        data.load(x, u);
        let m = &self.model;
        let mut xi = TangentMatrix::<NDX>::identity();
        let mut stance = from;
        let lifted = from.0 & !to.0;
        for foot in 0..NUM_LEGS {
            if lifted >> foot & 1 == 0 {
                continue;
            }
            match liftoff_saltation(m, &mut data.dynamics, &data.q, &data.v, &data.tau, stance, foot) {
                Ok(s) => xi = copy_square(s) * xi,
                // λ not decreasing: q̈ is continuous through λ = 0, so Ξ = I.
                Err(DynamicsError::NonTransversalEvent) => {}
                Err(e) => return Err(e),
            }
            stance = StanceSet(stance.0 & !(1 << foot));
        }
        let landed = StanceSet(to.0 & !from.0);
        if landed.is_empty() {
            return Ok(xi);
        }
        let first = landed.0.trailing_zeros() as usize;
        let jac = foot_jacobians(m, &mut data.dynamics, &data.q)?;
        let jz: f64 = (0..NV).map(|c| jac[(3 * first + 2, c)] * data.v[c]).sum();
        let td = if jz < -self.settings.grazing_speed {
            simultaneous_touchdown_saltation(m, &mut data.dynamics, &data.q, &data.v, &data.tau, stance, landed).map(copy_square)
        } else {
            Err(DynamicsError::NonTransversalEvent)
        };
        let td = match td {
            Ok(s) => s,
            Err(DynamicsError::NonTransversalEvent) => self.impact_reset_jacobian(data, to)?,
            Err(e) => return Err(e),
        };
        Ok(td * xi)
    }

    /// D_xR of the plastic impact into `post` at the loaded (q, v⁻).
    fn impact_reset_jacobian(&self, data: &mut A1Data, post: StanceSet) -> Result<TangentMatrix<NDX>, DynamicsError> {
        let d = impact_map_derivatives(&self.model, &mut data.dynamics, &data.q, &data.v, post)?;
        let mut r = TangentMatrix::<NDX>::identity();
        for i in 0..NV {
            for j in 0..NV {
                r[(NV + i, j)] = d.v_plus_dq[(i, j)];
                r[(NV + i, NV + j)] = d.v_plus_dv[(i, j)];
            }
        }
        Ok(r)
    }
}

fn copy_square(m: &nalgebra::DMatrix<f64>) -> TangentMatrix<NDX> {
    TangentMatrix::<NDX>::from_fn(|i, j| m[(i, j)])
}

impl HybridSystem<NX, NDX, NUM_MOTORS> for A1 {
    type Mode = StanceSet;
    type Data = A1Data;

    fn create_data(&self) -> A1Data {
        A1Data { dynamics: Data::new(&self.model), q: DVector::zeros(NQ), v: DVector::zeros(NV), tau: DVector::zeros(NV), spare: DVector::zeros(NV) }
    }

    fn integrate(&self, x: &State, dx: &StateTangent) -> State {
        integrate_state(x, dx).unwrap_or_else(|_| Self::nan_state())
    }

    fn difference(&self, x0: &State, x1: &State) -> StateTangent {
        difference_state(x0, x1).unwrap_or_else(|_| StateTangent::from_element(f64::NAN))
    }

    fn integrate_jacobians(&self, _x: &State, v: &StateTangent, jx: &mut TangentMatrix<NDX>, jv: &mut TangentMatrix<NDX>) {
        integrate_state_jacobians(v, jx, jv);
    }

    fn transitions(&self, from: StanceSet) -> &[StanceSet] {
        &self.transitions[(from.0 & 0xF) as usize]
    }

    fn flow(&self, data: &mut A1Data, mode: StanceSet, _t: f64, x: &State, u: &Torques) -> StateTangent {
        data.load(x, u);
        let mut f = StateTangent::zeros();
        match stance_dynamics(&self.model, &mut data.dynamics, &data.q, &data.v, &data.tau, mode) {
            Ok(s) => {
                f.fixed_rows_mut::<NV>(0).copy_from(&x.fixed_rows::<NV>(NQ));
                for i in 0..NV {
                    f[NV + i] = s.ddq[i];
                }
            }
            Err(_) => f.fill(f64::NAN),
        }
        f
    }

    fn flow_jacobians(
        &self,
        data: &mut A1Data,
        mode: StanceSet,
        _t: f64,
        x: &State,
        u: &Torques,
        fx: &mut TangentMatrix<NDX>,
        fu: &mut InputMatrix<NDX, NUM_MOTORS>,
    ) {
        data.load(x, u);
        match flow_jacobians(&self.model, &mut data.dynamics, &data.q, &data.v, &data.tau, mode) {
            Ok(()) => {
                let hy = &data.dynamics.hybrid;
                *fx = copy_square(&hy.flow_dx);
                *fu = InputMatrix::<NDX, NUM_MOTORS>::from_fn(|i, j| hy.flow_dtau[(i, 6 + j)]);
            }
            Err(_) => {
                fx.fill(f64::NAN);
                fu.fill(f64::NAN);
            }
        }
    }

    fn guard(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, _t: f64, x: &State, u: &Torques) -> f64 {
        let (foot, touchdown) = Self::edge(from, to);
        data.load(x, u);
        let m = &self.model;
        if touchdown {
            match dynamics::foot_positions(m, &mut data.dynamics, &data.q) {
                Ok(p) => p[foot].z - m.feet[foot].radius,
                Err(_) => f64::NAN,
            }
        } else {
            match stance_dynamics(m, &mut data.dynamics, &data.q, &data.v, &data.tau, from) {
                Ok(s) => s.force[3 * foot + 2],
                Err(_) => f64::NAN,
            }
        }
    }

    fn guard_jacobian(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, _t: f64, x: &State, u: &Torques) -> GuardJacobian<NDX, NUM_MOTORS> {
        let (foot, touchdown) = Self::edge(from, to);
        data.load(x, u);
        let m = &self.model;
        let mut g = GuardJacobian::state_only(StateTangent::zeros());
        let row = 3 * foot + 2;
        if touchdown {
            match foot_jacobians(m, &mut data.dynamics, &data.q) {
                Ok(j) => (0..NV).for_each(|c| g.dx[c] = j[(row, c)]),
                Err(_) => g.dx.fill(f64::NAN),
            }
        } else {
            match stance_dynamics_derivatives(m, &mut data.dynamics, &data.q, &data.v, &data.tau, from) {
                Ok(d) => {
                    for c in 0..NV {
                        g.dx[c] = d.force_dq[(row, c)];
                        g.dx[NV + c] = d.force_dv[(row, c)];
                    }
                    for c in 0..NUM_MOTORS {
                        g.du[c] = d.force_dtau[(row, 6 + c)];
                    }
                }
                Err(_) => g.dx.fill(f64::NAN),
            }
        }
        g
    }

    fn reset(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, _t: f64, x: &State, u: &Torques) -> State {
        let landed = to.0 & !from.0;
        if landed == 0 {
            return *x;
        }
        data.load(x, u);
        match impact_map(&self.model, &mut data.dynamics, &data.q, &data.v, to) {
            Ok(s) => {
                let mut out = *x;
                for i in 0..NV {
                    out[NQ + i] = s.v_plus[i];
                }
                out
            }
            Err(_) => Self::nan_state(),
        }
    }

    fn reset_jacobian(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, _t: f64, x: &State, u: &Torques) -> ResetJacobian<NDX, NUM_MOTORS> {
        if to.0 & !from.0 == 0 {
            return ResetJacobian::identity();
        }
        data.load(x, u);
        match self.impact_reset_jacobian(data, to) {
            Ok(r) => ResetJacobian::state_only(r),
            Err(_) => ResetJacobian::state_only(TangentMatrix::from_element(f64::NAN)),
        }
    }

    fn saltation_override(&self, data: &mut A1Data, from: StanceSet, to: StanceSet, _t: f64, x: &State, u: &Torques) -> Option<TangentMatrix<NDX>> {
        Some(self.mask_change_saltation(data, from, to, x, u).unwrap_or_else(|_| TangentMatrix::from_element(f64::NAN)))
    }

    fn exact_flow(
        &self,
        data: &mut A1Data,
        mode: StanceSet,
        _t: f64,
        x: &State,
        u: &Torques,
        h: f64,
        jac: Option<(&mut TangentMatrix<NDX>, &mut InputMatrix<NDX, NUM_MOTORS>)>,
    ) -> Option<State> {
        Some(step::discrete_step(self.settings.step, self.settings.foot_contact(), &self.model, data, mode, x, u, h, jac).unwrap_or_else(|_| Self::nan_state()))
    }
}
