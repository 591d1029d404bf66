//! The locomotion controller: gait → footholds and swing targets → forces (Convex MPC or
//! Instant QP) → leg torques, with the safe fallback.
//!
//! One [`Locomotion::step`] per 1 kHz tick takes the robot's (q, v) in the model's layout and
//! the sensed contact mask and returns the motor command (SDK order). Reference: hold the
//! start position laterally, the start yaw and the stand height; forward position and velocity
//! follow the gait's speed ramp along the start heading (MIT keeps the desired position within
//! ±0.1 m of the measured one, unitree_guide within ±0.05 m; so do we).
//!
//! Failure rule: a QP that fails holds the last good forces (rotated with the body, as MIT
//! holds them in body axes) for up to `hold_s`; past that the controller latches a stand (PD
//! hold of the stand pose at Unitree's stance gains), which needs no solver at all. A command
//! with a non-finite torque is never returned: it is replaced by that stand.

use dynamics::{Data, Model, MotorMap};
use nalgebra::{DVector, SVector, UnitQuaternion, Vector3};
use robot::NUM_LEGS;

use crate::gait::{Gait, GaitSettings, LegPhase};
use crate::iqp::{BodyState, BodyTarget, InstantQp, IqpSettings};
use crate::legs::{leg_torques, LegGains, LegTask};
use crate::mpc::{ConvexMpc, MpcSettings, MAX_HORIZON};
use crate::srbd::{rot_z, Body, NX};
use crate::swing::{foothold, swing_point, swing_start_under_way, FootholdSettings};
use crate::{Command, ControlError};

/// Which force planner runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerKind {
    /// Convex MPC at 1/dt (40 Hz by default), also re-solved when the stance set changes.
    ConvexMpc,
    /// Instant QP on every tick.
    InstantQp,
}

/// Everything the controller is tuned by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Force planner.
    pub planner: PlannerKind,
    /// Gait.
    pub gait: GaitSettings,
    /// Footholds and swing height.
    pub foothold: FootholdSettings,
    /// Convex MPC.
    pub mpc: MpcSettings,
    /// Instant QP.
    pub iqp: IqpSettings,
    /// Leg gains.
    pub legs: LegGains,
    /// Use the sensed contact where it disagrees with the schedule (early touchdown in the
    /// second half of swing counts as stance; no contact after the first quarter of stance
    /// gets no force). Off: the schedule is the truth (MIT, unitree_guide).
    pub actual_contact: bool,
    /// How long failed solves hold the last forces before the stand fallback, s.
    pub hold_s: f64,
    /// Control period, s.
    pub dt: f64,
    /// Largest distance the desired position leads the measured one, m.
    pub max_pos_error: f64,
}

impl Settings {
    /// The defaults for one planner: the Instant QP uses the actual contact state (VI-C).
    pub fn for_planner(planner: PlannerKind) -> Self {
        Self {
            planner,
            gait: GaitSettings::default(),
            foothold: FootholdSettings::default(),
            mpc: MpcSettings::default(),
            iqp: IqpSettings::default(),
            legs: LegGains::default(),
            actual_contact: planner == PlannerKind::InstantQp,
            hold_s: 0.1,
            dt: 0.001,
            max_pos_error: 0.1,
        }
    }
}

/// Counters of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Solves attempted.
    pub solves: u64,
    /// Solves that failed.
    pub failures: u64,
    /// Whether the stand fallback latched.
    pub fallback: bool,
    /// Wall time of the last solve's set-up (reference, condensing, QP data), ns; 0 if none ran this tick.
    pub last_build_ns: u64,
    /// Wall time of the last solve's QP (clarabel set-up and iterations), ns; 0 if none ran this tick.
    pub last_qp_ns: u64,
}

/// The controller.
pub struct Locomotion {
    /// Settings.
    pub s: Settings,
    /// The gait scheduler.
    pub gait: Gait,
    /// The rigid body.
    pub body: Body,
    /// Counters.
    pub stats: Stats,
    /// Last error of a solve, if any.
    pub last_error: Option<ControlError>,
    /// Forces of the current tick (world, N), SDK leg order.
    pub forces: [Vector3<f64>; NUM_LEGS],
    /// Legs treated as stance on the current tick.
    pub stance: u8,
    /// What each leg was asked to do on the current tick (stance: its force; swing or a lost
    /// stance foot: the foot target). Meaningless once the stand fallback has latched.
    pub tasks: [LegTask; NUM_LEGS],
    model: Model,
    data: Data,
    map: MotorMap,
    /// The Convex MPC (its settings may be changed between ticks).
    pub mpc: ConvexMpc,
    /// The Instant QP (its settings may be changed between ticks).
    pub iqp: InstantQp,
    com_offset_b: Vector3<f64>,
    nominal_b: [Vector3<f64>; NUM_LEGS],
    start: Option<(Vector3<f64>, f64)>,
    forces_body: [Vector3<f64>; NUM_LEGS],
    tick: u64,
    last_solve_tick: Option<u64>,
    last_stance: u8,
    fail_since: Option<f64>,
    swing_start: [Vector3<f64>; NUM_LEGS],
    in_swing: [bool; NUM_LEGS],
    xref: [SVector<f64, NX>; MAX_HORIZON],
    table: [u8; MAX_HORIZON],
    gravity: DVector<f64>,
    feet_p: [Vector3<f64>; NUM_LEGS],
    feet_v: [Vector3<f64>; NUM_LEGS],
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

impl Locomotion {
    /// A controller for the A1 with settings `s`.
    pub fn new(s: Settings) -> Result<Self, ControlError> {
        let model = Model::a1().map_err(|_| ControlError::Model("A1 model"))?;
        let mut data = Data::new(&model);
        let map = MotorMap::new(&model).map_err(|_| ControlError::Model("motor map"))?;
        let body = Body::a1()?;
        // Stand pose facts: CoM offset from the base and the feet under it (base frame; the
        // stand configuration is level with yaw 0, so world axes are base axes).
        let q = dynamics::stand_configuration(&model, &mut data, &map, &robot::STAND_POSE)?;
        let v = DVector::zeros(model.nv);
        let com = dynamics::centroidal(&model, &mut data, &q, &v)?.com;
        let base = Vector3::new(q[0], q[1], q[2]);
        let feet = dynamics::foot_positions(&model, &mut data, &q)?;
        let nominal_b = std::array::from_fn(|i| feet[i] - base);
        Ok(Self {
            gait: Gait::new(s.gait),
            body,
            stats: Stats::default(),
            last_error: None,
            forces: [Vector3::zeros(); NUM_LEGS],
            stance: 0b1111,
            tasks: [LegTask::Force(Vector3::zeros()); NUM_LEGS],
            mpc: ConvexMpc::new(body, s.mpc),
            iqp: InstantQp::new(body, s.iqp),
            com_offset_b: com - base,
            nominal_b,
            start: None,
            forces_body: [Vector3::zeros(); NUM_LEGS],
            tick: 0,
            last_solve_tick: None,
            last_stance: 0b1111,
            fail_since: None,
            swing_start: [Vector3::zeros(); NUM_LEGS],
            in_swing: [false; NUM_LEGS],
            xref: [SVector::zeros(); MAX_HORIZON],
            table: [0; MAX_HORIZON],
            gravity: DVector::zeros(model.nv),
            feet_p: [Vector3::zeros(); NUM_LEGS],
            feet_v: [Vector3::zeros(); NUM_LEGS],
            model,
            data,
            map,
            s,
        })
    }

    /// The kinematics of the current tick, as [`leg_torques`] used them: the stacked world foot
    /// Jacobian (12 × 18, rows 3i.. = SDK foot i, columns in the model's velocity order), foot
    /// centres and velocities (world), and the gravity torques (model order). A planner that
    /// encodes the tick's command for another process (the baselines' `Trajectory`) reads them.
    pub fn kinematics(&self) -> (&nalgebra::DMatrix<f64>, &[Vector3<f64>; NUM_LEGS], &[Vector3<f64>; NUM_LEGS], &DVector<f64>) {
        (&self.data.feet.jacobian, &self.feet_p, &self.feet_v, &self.gravity)
    }

    /// The motor map (SDK motor → model index).
    pub fn motor_map(&self) -> &MotorMap {
        &self.map
    }

    /// The stand fallback's command.
    pub fn stand_command() -> Command {
        Command::stand()
    }

    /// One control tick at robot time `t`: (q, v) in the model layout (Pinocchio's free flyer,
    /// base velocity in base axes), `sensed` the feet in contact (bit i = SDK leg i).
    pub fn step(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, sensed: u8) -> Command {
        self.tick += 1;
        (self.stats.last_build_ns, self.stats.last_qp_ns) = (0, 0);
        if self.stats.fallback {
            return Self::stand_command();
        }
        match self.step_inner(t, q, v, sensed) {
            Ok(tau) if tau.iter().all(|x| x.is_finite()) => Command::torques(&tau, self.s.legs.joint_kd),
            Ok(_) => self.latch_fallback(ControlError::NonFiniteData),
            Err(e) => self.latch_fallback(e),
        }
    }

    fn latch_fallback(&mut self, e: ControlError) -> Command {
        self.last_error = Some(e);
        self.stats.fallback = true;
        Self::stand_command()
    }

    fn step_inner(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, sensed: u8) -> Result<[f64; 12], ControlError> {
        if q.len() != self.model.nq || v.len() != self.model.nv || !q.iter().chain(v.iter()).all(|x| x.is_finite()) {
            return Err(ControlError::BadInput("state of the wrong size or not finite"));
        }
        let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
        let base = Vector3::new(q[0], q[1], q[2]);
        let x = BodyState { p: base + rot * self.com_offset_b, v: rot * Vector3::new(v[0], v[1], v[2]), rot, omega: rot * Vector3::new(v[3], v[4], v[5]) };
        let (roll, pitch, yaw_raw) = robot::attitude::roll_pitch_yaw(&[rot.i, rot.j, rot.k, rot.w]);
        // The reference starts where the robot is. A controller whose first tick is past the
        // gait's start (its clock pinned to robot time, started mid-walk) puts the distance the
        // command has covered by `t` behind that point, so it asks for the robot's position now,
        // not for where a walk from its own start would be.
        let gait = self.gait;
        let (p0, yaw0) = *self.start.get_or_insert_with(|| (x.p - rot_z(yaw_raw) * Vector3::new(gait.distance(t), 0.0, 0.0), yaw_raw));
        let yaw = yaw0 + wrap(yaw_raw - yaw0);
        let heading = rot_z(yaw0);
        // Desired CoM at time τ along the start heading, held laterally and at the start height.
        let p_des = |g: &Gait, tau: f64| p0 + heading * Vector3::new(g.distance(tau), 0.0, 0.0);
        let v_des = |g: &Gait, tau: f64| heading * Vector3::new(g.speed(tau), 0.0, 0.0);
        let mut lead = p_des(&self.gait, t) - x.p;
        lead.z = 0.0;
        let clamp = if lead.norm() > self.s.max_pos_error { lead * (self.s.max_pos_error / lead.norm()) - lead } else { Vector3::zeros() };

        // Gravity first: its RNEA pass reuses the kinematics that foot_kinematics then refills.
        self.gravity.copy_from(dynamics::gravity_torques(&self.model, &mut self.data, q)?);
        dynamics::foot_kinematics(&self.model, &mut self.data, q, v)?;
        let feet_p: [Vector3<f64>; 4] = std::array::from_fn(|i| self.data.feet.position[i]);
        let feet_v: [Vector3<f64>; 4] = std::array::from_fn(|i| self.data.feet.velocity[i]);
        (self.feet_p, self.feet_v) = (feet_p, feet_v);

        // Stance set and swing targets.
        let ground = robot::FOOT_RADIUS - 0.005;
        let mut tasks = [LegTask::Force(Vector3::zeros()); 4];
        let mut stance = 0u8;
        let mut lever = [Vector3::zeros(); 4];
        let vd_now = v_des(&self.gait, t);
        for i in 0..4 {
            let touching = sensed >> i & 1 == 1;
            let phase = self.gait.leg(i, t);
            let on_ground = match phase {
                LegPhase::Stance(p) => !(self.s.actual_contact && p > 0.25 && !touching),
                LegPhase::Swing(p) => self.s.actual_contact && p > 0.5 && touching,
            };
            let contact_point = feet_p[i] - Vector3::new(0.0, 0.0, robot::FOOT_RADIUS);
            lever[i] = contact_point - x.p;
            if on_ground {
                stance |= 1 << i;
                self.in_swing[i] = false;
                continue;
            }
            match phase {
                LegPhase::Swing(s) => {
                    let nominal = base + rot_z(yaw) * self.nominal_b[i];
                    let end = foothold(&self.s.foothold, &nominal, &x.v, &vd_now, self.gait.swing_left_s(i, t), self.gait.stance_s(), ground);
                    if !self.in_swing[i] {
                        // A swing under way at the controller's first tick (started mid-walk, as a
                        // planner swapped in): the lift-off point that puts the foot where it is.
                        self.swing_start[i] = if self.tick == 1 && s > 0.0 { swing_start_under_way(&feet_p[i], &end, s) } else { feet_p[i] };
                        self.in_swing[i] = true;
                    }
                    let sp = swing_point(&self.swing_start[i], &end, self.s.foothold.height_m, s, self.gait.swing_s());
                    tasks[i] = LegTask::Track { p: sp.p, v: sp.v };
                    // The foot will push from where it lands, not from where it is now.
                    lever[i] = end - Vector3::new(0.0, 0.0, robot::FOOT_RADIUS) - x.p;
                }
                LegPhase::Stance(_) => {
                    // Contact lost in stance: reach down where the foot is.
                    tasks[i] = LegTask::Track { p: Vector3::new(feet_p[i].x, feet_p[i].y, ground - 0.02), v: Vector3::zeros() };
                }
            }
        }
        self.stance = stance;

        // Forces.
        let solved = match self.s.planner {
            PlannerKind::InstantQp => {
                let target = BodyTarget { p: p_des(&self.gait, t) + clamp, v: vd_now, yaw: yaw0 };
                let b = self.iqp.desired_wrench(&x, &target);
                self.stats.solves += 1;
                let t0 = std::time::Instant::now();
                let built = self.iqp.build(&b, &lever, stance);
                let t1 = std::time::Instant::now();
                let r = built.and_then(|_| self.iqp.solve());
                self.stats.last_build_ns = (t1 - t0).as_nanos() as u64;
                self.stats.last_qp_ns = t1.elapsed().as_nanos() as u64;
                Some(r)
            }
            PlannerKind::ConvexMpc => {
                let every = (self.s.mpc.dt / self.s.dt).round().max(1.0) as u64;
                let due = self.last_solve_tick.is_none_or(|k| self.tick - k >= every) || stance != self.last_stance;
                if due {
                    self.last_solve_tick = Some(self.tick);
                    let n = self.mpc.s.horizon;
                    let dt = self.mpc.s.dt;
                    let x0 = SVector::<f64, NX>::from_column_slice(&[
                        roll,
                        pitch,
                        yaw,
                        x.p.x,
                        x.p.y,
                        x.p.z,
                        x.omega.x,
                        x.omega.y,
                        x.omega.z,
                        x.v.x,
                        x.v.y,
                        x.v.z,
                        -robot::GRAVITY,
                    ]);
                    let pd0 = p_des(&self.gait, t);
                    for k in 0..n {
                        let tau = t + (k + 1) as f64 * dt;
                        let pk = p_des(&self.gait, tau) - pd0 + pd0 + clamp;
                        let vk = v_des(&self.gait, tau);
                        self.xref[k] =
                            SVector::<f64, NX>::from_column_slice(&[0.0, 0.0, yaw0, pk.x, pk.y, p0.z, 0.0, 0.0, 0.0, vk.x, vk.y, 0.0, -robot::GRAVITY]);
                        self.table[k] = if k == 0 { stance } else { self.gait.stance_mask(t + (k as f64 + 0.5) * dt) };
                    }
                    self.stats.solves += 1;
                    let t0 = std::time::Instant::now();
                    let built = self.mpc.build(&x0, &self.xref[..n], &self.table[..n], yaw, &lever);
                    let t1 = std::time::Instant::now();
                    let r = built.and_then(|_| self.mpc.solve());
                    self.stats.last_build_ns = (t1 - t0).as_nanos() as u64;
                    self.stats.last_qp_ns = t1.elapsed().as_nanos() as u64;
                    Some(r)
                } else {
                    None
                }
            }
        };
        self.last_stance = stance;
        match solved {
            Some(Ok(f)) => {
                self.fail_since = None;
                self.forces_body = std::array::from_fn(|i| rot.inverse() * f[i]);
            }
            Some(Err(e)) => {
                self.stats.failures += 1;
                self.last_error = Some(e);
                let since = *self.fail_since.get_or_insert(t);
                if t - since >= self.s.hold_s {
                    return Err(e);
                }
            }
            None => {}
        }
        for i in 0..4 {
            let f = rot * self.forces_body[i];
            self.forces[i] = if stance >> i & 1 == 1 { f } else { Vector3::zeros() };
            if stance >> i & 1 == 1 {
                tasks[i] = LegTask::Force(self.forces[i]);
            }
        }
        self.tasks = tasks;
        let jac = &self.data.feet.jacobian;
        Ok(leg_torques(&self.map, jac, &feet_p, &feet_v, &self.gravity, &tasks, &self.s.legs))
    }
}
