//! One time step: the pipeline of the simulator, holding only scratch memory.
//!
//! With dt the step, D the implicit motor/damping diagonal and τ̂ the motor torque predicted with
//! the position look-ahead (see below), a step solves
//!
//! ```text
//! (M + D) (v⁺ − v) = dt (Sᵀ τ̂ − d v − b) + Jᵀ λ,      q⁺ = q ⊕ v⁺ dt
//! ```
//!
//! where D = dt kd + dt² kp per motor (+ dt d for the joints' viscous damping d) is the implicit
//! fold of the board's PD law ([`crate::motor`]); a motor whose torque leaves its envelope
//! (peak 33.5 N·m, driving torque falling to zero at the no-load speed) is re-solved with its
//! torque fixed at the envelope (explicit, D = 0).
//!
//! Pipeline per step: CRBA, RNEA bias and foot Jacobians from `dynamics`, body-point gaps;
//! motor prediction; then per saturation pass: factor M + D, free velocity, contact problem (the
//! feet and the body points below the margin, [`crate::contact`]; Delassus from the sparse
//! factor, [`crate::delassus`]), contact solve, v⁺. Finally q⁺ and the quarantine check: a
//! non-finite or runaway state is rolled back and reported, never stored.

use std::sync::Arc;

use dynamics::{
    cholesky, crba, foot_jacobians_at_placements, integrate, mass_solve_in_place, nonlinear_effects_at_placements, point_jacobian_columns, Data, Model,
    MotorMap,
};
use nalgebra::{DVector, SMatrix, SVector, Vector3};
use robot::{NQ, NUM_LEGS, NUM_MOTORS, NV};

use crate::command::MotorCommand;
use crate::contact::body::{BodyPoints, NUM_BODY_POINTS};
use crate::contact::pgs::PgsSolver;
use crate::contact::{ContactProblem, SolveInfo, MAX_ROWS};
use crate::delassus::DelassusBuilder;
use crate::motor::MotorStep;
use crate::params::{ParamError, SimParams};
use crate::report::{StepFault, StepReport};
use crate::state::SimState;

/// Why a simulator could not be built or a step could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The model is not an A1-shaped quadruped (nq 19, nv 18, 4 feet, the SDK joint names).
    #[error("unsupported model: {0}")]
    UnsupportedModel(String),
    /// The state passed in has the wrong sizes or non-finite entries.
    #[error("invalid state: {0}")]
    InvalidState(&'static str),
    /// A `dynamics` call failed outside a step (e.g. building the stand pose).
    #[error("dynamics: {0}")]
    Dynamics(#[from] dynamics::DynamicsError),
}

/// The simulator: an immutable model and parameters, plus scratch (one per thread).
#[derive(Debug, Clone)]
pub struct Simulator {
    model: Arc<Model>,
    map: MotorMap,
    params: SimParams,
    data: Data,
    /// M's diagonal before the implicit terms.
    mass_diagonal: [f64; NV],
    motors: MotorStep,
    rhs: DVector<f64>,
    v_free: DVector<f64>,
    v_next: DVector<f64>,
    q_next: DVector<f64>,
    step_vector: DVector<f64>,
    column: DVector<f64>,
    /// Collision points besides the feet (trunk, hips, thighs, knees).
    body: BodyPoints,
    /// Whether the body points collide (off only to show what a feet-only contact does).
    body_collision: bool,
    /// Active Jacobian rows (slot-major).
    jacobian: SMatrix<f64, MAX_ROWS, NV>,
    delassus: DelassusBuilder,
    problem: ContactProblem,
    lambda: SVector<f64, MAX_ROWS>,
    solver: PgsSolver,
    report: StepReport,
}

impl Simulator {
    /// A simulator of `model` (the A1 or a variant of it, e.g. with randomised masses).
    pub fn new(model: Arc<Model>, params: SimParams) -> Result<Self, SimError> {
        params.validate()?;
        if model.nq != NQ || model.nv != NV || model.nfeet() != NUM_LEGS {
            return Err(SimError::UnsupportedModel(format!("nq {} nv {} feet {} (need {NQ}, {NV}, {NUM_LEGS})", model.nq, model.nv, model.nfeet())));
        }
        let map = MotorMap::new(&model).map_err(|e| SimError::UnsupportedModel(e.to_string()))?;
        let body = BodyPoints::new(&model).map_err(SimError::UnsupportedModel)?;
        let data = Data::new(&model);
        let z = || DVector::zeros(NV);
        Ok(Self {
            map,
            params,
            data,
            mass_diagonal: [0.0; NV],
            motors: MotorStep::default(),
            rhs: z(),
            v_free: z(),
            v_next: z(),
            q_next: DVector::zeros(NQ),
            step_vector: z(),
            column: z(),
            jacobian: SMatrix::zeros(),
            delassus: DelassusBuilder::new(&model, &body),
            body,
            body_collision: true,
            problem: ContactProblem::default(),
            lambda: SVector::zeros(),
            solver: PgsSolver::default(),
            report: StepReport::default(),
            model,
        })
    }

    /// The A1 from the shipped URDF with `params`.
    pub fn a1(params: SimParams) -> Result<Self, SimError> {
        let model = Model::a1().map_err(|e| SimError::UnsupportedModel(e.to_string()))?;
        Self::new(Arc::new(model), params)
    }

    /// The model.
    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// Changes the ground friction coefficient μ (e.g. a randomised plant); must be ≥ 0.
    pub fn set_friction(&mut self, mu: f64) -> Result<(), SimError> {
        let mut p = self.params;
        p.contact.friction = mu;
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Changes the time step, s (e.g. a rollout engine told its knot interval per call).
    pub fn set_dt(&mut self, dt: f64) -> Result<(), SimError> {
        let mut p = self.params;
        p.dt = dt;
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Turns the body points' collision (trunk, hips, thighs, knees) on (the default) or off.
    /// Off, only the feet touch the ground and a fallen robot sinks through it — the simulator
    /// before body shapes, kept so that a test can show what its body contact prevents.
    pub fn set_body_collision(&mut self, on: bool) {
        self.body_collision = on;
    }

    /// Whether the body points collide.
    pub fn body_collision(&self) -> bool {
        self.body_collision
    }

    /// The body points (kinds, bodies, supports).
    pub fn body_points(&self) -> &BodyPoints {
        &self.body
    }

    /// The permutation between SDK motor order and the model's joint order.
    pub fn motor_map(&self) -> &MotorMap {
        &self.map
    }

    /// The report of the last step.
    pub fn last_report(&self) -> &StepReport {
        &self.report
    }

    /// The stand pose `joints` (SDK order) with the lowest foot `height` above the ground, at rest.
    pub fn stand_state(&mut self, joints: &[f64; NUM_MOTORS], height: f64) -> Result<SimState, SimError> {
        let mut q = dynamics::stand_configuration(&self.model, &mut self.data, &self.map, joints)?;
        q[2] += self.params.contact.ground_height + height;
        let mut s = SimState::at_rest(q);
        s.contact_mask = self.touching_mask(&s)?;
        Ok(s)
    }

    /// Sphere centres of the feet at `state`, world frame, m (SDK leg order).
    pub fn foot_positions(&mut self, state: &SimState) -> Result<[Vector3<f64>; NUM_LEGS], SimError> {
        let p = dynamics::foot_positions(&self.model, &mut self.data, &state.q)?;
        Ok(std::array::from_fn(|i| p[i]))
    }

    /// Gap of each body point's lowest point to the ground at `state`, m (order of
    /// [`crate::contact::body`]), for states not produced by a step.
    pub fn body_gaps(&mut self, state: &SimState) -> Result<[f64; NUM_BODY_POINTS], SimError> {
        dynamics::forward_kinematics(&self.model, &mut self.data, &state.q)?;
        let mut gaps = [0.0; NUM_BODY_POINTS];
        self.body.place(&self.data, self.params.contact.ground_height, &mut gaps);
        Ok(gaps)
    }

    /// Feet whose gap is below `contact.touch-gap` at `state` (for states not produced by a step).
    pub fn touching_mask(&mut self, state: &SimState) -> Result<u8, SimError> {
        let p = self.foot_positions(state)?;
        let c = &self.params.contact;
        Ok((0..NUM_LEGS).fold(0u8, |m, i| {
            let gap = p[i].z - self.model.feet[i].radius - c.ground_height;
            if gap < c.touch_gap {
                m | 1 << i
            } else {
                m
            }
        }))
    }

    /// Advances `state` by one step of `params.dt` under `command` (SDK order).
    ///
    /// Invalid motor commands drive nothing and are flagged; a step whose result would be
    /// non-finite (or faster than `max-speed`) leaves q and v unchanged and reports a fault.
    /// Allocates nothing. Errors only for a state of the wrong size or with non-finite entries.
    pub fn step(&mut self, state: &mut SimState, command: &MotorCommand) -> Result<&StepReport, SimError> {
        if state.q.len() != NQ || state.v.len() != NV {
            return Err(SimError::InvalidState("q must have 19 entries and v 18"));
        }
        if !state.is_valid() {
            return Err(SimError::InvalidState("non-finite entries"));
        }
        self.report = StepReport::default();
        match self.step_inner(state, command) {
            Ok(()) => {}
            Err(e) => self.report.fault = Some(StepFault::Dynamics(e)),
        }
        if self.report.fault.is_none() && !self.next_state_is_sane() {
            self.report.fault = Some(StepFault::NonFiniteState);
        }
        state.tick += 1;
        if self.report.fault.is_some() {
            // Quarantine: keep the last valid (q, v); drop the warm start.
            state.impulse = [Vector3::zeros(); NUM_LEGS];
            state.body_impulse = [Vector3::zeros(); NUM_BODY_POINTS];
            self.report.contact_mask = state.contact_mask;
            return Ok(&self.report);
        }
        state.q.copy_from(&self.q_next);
        state.v.copy_from(&self.v_next);
        let dt = self.params.dt;
        let threshold = self.params.contact.force_threshold;
        let mut mask = 0u8;
        let mut body_mask = 0u32;
        state.impulse = [Vector3::zeros(); NUM_LEGS];
        state.body_impulse = [Vector3::zeros(); NUM_BODY_POINTS];
        for s in 0..self.problem.count {
            let c = self.problem.point[s];
            let impulse = Vector3::new(self.lambda[3 * s], self.lambda[3 * s + 1], self.lambda[3 * s + 2]);
            let loaded = impulse.z / dt > threshold;
            if c < NUM_LEGS {
                state.impulse[c] = impulse;
                self.report.contact_force[c] = impulse / dt;
                mask |= u8::from(loaded) << c;
            } else {
                let b = c - NUM_LEGS;
                state.body_impulse[b] = impulse;
                self.report.body_contact_force[b] = impulse / dt;
                body_mask |= u32::from(loaded) << b;
            }
        }
        state.contact_mask = mask;
        self.report.contact_mask = mask;
        self.report.body_contact_mask = body_mask;
        Ok(&self.report)
    }

    fn next_state_is_sane(&self) -> bool {
        let limit = self.params.max_speed;
        self.q_next.iter().all(|x| x.is_finite()) && self.v_next.iter().all(|x| x.is_finite() && x.abs() <= limit)
    }

    fn step_inner(&mut self, state: &SimState, command: &MotorCommand) -> Result<(), dynamics::DynamicsError> {
        let dt = self.params.dt;
        let (q, v) = (&state.q, &state.v);
        crba(&self.model, &mut self.data, q)?;
        for j in 0..NV {
            self.mass_diagonal[j] = self.data.crba.mass_matrix[(j, j)];
        }
        // CRBA left the joint placements at q: RNEA and the foot pass reuse them.
        nonlinear_effects_at_placements(&self.model, &mut self.data, v)?;
        foot_jacobians_at_placements(&self.model, &mut self.data)?;
        self.record_contact_points();
        let mut saturated = self.motors.predict(&self.params.motor, &self.map, dt, state, command);
        self.report.invalid_command_mask = self.motors.invalid;
        let passes = self.params.motor.saturation_passes;
        let mut pass = 0;
        loop {
            self.solve_velocity(state, saturated)?;
            pass += 1;
            if pass > passes {
                break;
            }
            let (map, v_next) = (&self.map, &self.v_next);
            let newly = self.motors.newly_saturated(&self.params.motor, dt, saturated, |i| {
                let j = map.v_index(i);
                (v[j], v_next[j])
            });
            if newly == 0 {
                break;
            }
            saturated |= newly;
        }
        self.report.passes = pass;
        self.report.saturated_mask = saturated;
        for i in 0..NUM_MOTORS {
            let j = self.map.v_index(i);
            self.report.applied_torque[i] =
                if saturated >> i & 1 == 1 { self.motors.saturated_torque[i] } else { self.motors.end_of_step_torque(i, dt, v[j], self.v_next[j]) };
        }
        for j in 0..NV {
            self.step_vector[j] = self.v_next[j] * dt;
        }
        integrate(&self.model, q, &self.step_vector, &mut self.q_next)
    }

    /// Gaps of the feet and the body points at the step's q (the placements of the foot pass).
    fn record_contact_points(&mut self) {
        let ground = self.params.contact.ground_height;
        let mut deepest: f64 = 0.0;
        for f in 0..NUM_LEGS {
            let p = self.data.feet.position[f];
            let gap = p.z - self.model.feet[f].radius - ground;
            self.report.foot_position[f] = p;
            self.report.gap[f] = gap;
            deepest = deepest.max(-gap);
        }
        self.body.place(&self.data, ground, &mut self.report.body_gap);
        if self.body_collision {
            deepest = self.report.body_gap.iter().fold(deepest, |d, &g| d.max(-g));
        }
        self.report.max_penetration = deepest;
    }

    /// One pass: factor M + D, free velocity, contacts, v⁺ (into `v_next`).
    fn solve_velocity(&mut self, state: &SimState, saturated: u16) -> Result<(), dynamics::DynamicsError> {
        let dt = self.params.dt;
        let damping = self.params.motor.joint_damping;
        let v = &state.v;
        let nle = &self.data.rnea.nle;
        for j in 0..NV {
            self.data.crba.mass_matrix[(j, j)] = self.mass_diagonal[j];
            self.rhs[j] = -dt * nle[j];
        }
        for i in 0..NUM_MOTORS {
            let j = self.map.v_index(i);
            let (tau, implicit) = self.motors.solve_terms(i, saturated);
            self.data.crba.mass_matrix[(j, j)] = self.mass_diagonal[j] + implicit + dt * damping;
            self.rhs[j] += dt * (tau - damping * v[j]);
        }
        cholesky(&self.model, &mut self.data)?;
        mass_solve_in_place(&self.model, &self.data, &mut self.rhs)?;
        for j in 0..NV {
            self.v_free[j] = v[j] + self.rhs[j];
        }
        self.build_contacts(state)?;
        let info = self.solve_contacts(state);
        self.report.solve = info;
        // v⁺ = v_free + M̃⁻¹ Jᵀ λ.
        self.column.fill(0.0);
        for r in 0..3 * self.problem.count {
            let l = self.lambda[r];
            for j in 0..NV {
                self.column[j] += self.jacobian[(r, j)] * l;
            }
        }
        mass_solve_in_place(&self.model, &self.data, &mut self.column)?;
        for j in 0..NV {
            self.v_next[j] = self.v_free[j] + self.column[j];
        }
        Ok(())
    }

    /// Selects the contact points of the problem (feet, then body points) and builds J and the
    /// Delassus matrix.
    fn build_contacts(&mut self, _state: &SimState) -> Result<(), dynamics::DynamicsError> {
        let dt = self.params.dt;
        let c = self.params.contact;
        let jac = &self.data.feet.jacobian;
        let p = &mut self.problem;
        p.count = 0;
        p.friction = c.friction;
        for f in 0..NUM_LEGS {
            let support = &self.model.feet[f].support;
            let mut u = [0.0; 3];
            for (a, ua) in u.iter_mut().enumerate() {
                *ua = support.iter().map(|&j| jac[(3 * f + a, j)] * self.v_free[j]).sum();
            }
            let gap = self.report.gap[f];
            if gap + dt * u[2].min(0.0) >= c.margin {
                continue;
            }
            let s = p.count;
            p.point[s] = f;
            p.normal_bias[s] = if gap >= 0.0 { gap / dt } else { c.baumgarte * gap / dt };
            for a in 0..3 {
                p.u_free[3 * s + a] = u[a];
                for j in 0..NV {
                    self.jacobian[(3 * s + a, j)] = 0.0;
                }
                for &j in support {
                    self.jacobian[(3 * s + a, j)] = jac[(3 * f + a, j)];
                }
            }
            p.count += 1;
        }
        if self.body_collision {
            self.add_body_contacts();
        }
        let p = &mut self.problem;
        let count = p.count;
        self.delassus.build(&self.data.crba.ltdl, &self.jacobian, &p.point[..count], &mut p.delassus);
        Ok(())
    }

    /// Appends the body points that pass the feet's gap rule. A point that cannot reach the
    /// margin this step whatever its direction of motion is skipped before its Jacobian is built
    /// ([`BodyPoints::far_from_ground`]), so a robot on its feet pays a few flops per point.
    fn add_body_contacts(&mut self) {
        let dt = self.params.dt;
        let c = self.params.contact;
        if self.body.all_far_from_ground(c.margin, dt, &self.v_free) {
            return;
        }
        for b in 0..NUM_BODY_POINTS {
            let gap = self.report.body_gap[b];
            if self.body.far_from_ground(b, gap, c.margin, dt, &self.v_free) {
                continue;
            }
            let s = self.problem.count;
            for a in 0..3 {
                for j in 0..NV {
                    self.jacobian[(3 * s + a, j)] = 0.0;
                }
            }
            let (jacobian, v_free) = (&mut self.jacobian, &self.v_free);
            let mut u = Vector3::zeros();
            let point = self.body.position(b, &self.data);
            point_jacobian_columns(&self.model, &self.data, self.body.body(b), &point, |j, col| {
                for a in 0..3 {
                    jacobian[(3 * s + a, j)] = col[a];
                }
                u += col * v_free[j];
            });
            if gap + dt * u.z.min(0.0) >= c.margin {
                continue;
            }
            let p = &mut self.problem;
            p.point[s] = NUM_LEGS + b;
            p.normal_bias[s] = if gap >= 0.0 { gap / dt } else { c.baumgarte * gap / dt };
            for a in 0..3 {
                p.u_free[3 * s + a] = u[a];
            }
            p.count += 1;
        }
    }

    fn solve_contacts(&mut self, state: &SimState) -> SolveInfo {
        self.lambda.fill(0.0);
        for s in 0..self.problem.count {
            let c = self.problem.point[s];
            let w = if c < NUM_LEGS { state.impulse[c] } else { state.body_impulse[c - NUM_LEGS] };
            for a in 0..3 {
                self.lambda[3 * s + a] = w[a];
            }
        }
        let c = &self.params.contact;
        self.solver.solve(&self.problem, &mut self.lambda, c.pgs_sweeps, c.pgs_tolerance)
    }
}
