//! The generator: the Convex MPC trot of the `convex_walk` stack, in-process, deterministic.
//!
//! The loop is `baselines/examples/faithful/core.rs`'s in-process path: at every 1 ms tick the
//! simulator's **ground-truth** state is the estimate (`EstimatedState` from (q, v) and the raw
//! contact mask, no sensor noise), `baselines::BaselinePlanner::step` (Convex MPC, settings from
//! `baselines/config/walk.toml`, embedded at compile time) gives the motor command, and the
//! simulator (nominal `SimParams`, no scenario) applies it. Each step's report is accumulated
//! into 10 ms knots.

use crate::format::{fnv1a64, ContactKind, Event, GaitReference, Knot, Meta, Terminal, SCHEMA_VERSION};
use baselines::{BaselinePlanner, PlannerConfig};
use centroidal::gait::Gait;
use centroidal::PlannerKind;
use dynamics::chart::SdkChart;
use msgs::EstimatedState;
use nalgebra::SVector;
use robot::{NUM_LEGS, NUM_MOTORS};
use sim::{MotorCommand, MotorTarget, SimParams, SimState, Simulator};

/// The gait config of the `convex_walk` stack.
pub const WALK_TOML: &str = include_str!("../../baselines/config/walk.toml");

/// Ticks a foot's new raw contact state must hold before the debounced mask follows (the
/// default of `planner::SimRolloutSettings::debounce_substeps` at 1 ms substeps).
pub const DEBOUNCE_TICKS: u32 = 2;

/// Simulator ticks per knot (10 ms at 1 ms).
pub const TICKS_PER_KNOT: u32 = 10;

/// Why generation failed.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// Bad duration.
    #[error("duration must be a positive multiple of the knot interval, got {0} s")]
    Duration(f64),
    /// The walk config did not parse.
    #[error("walk.toml: {0}")]
    Config(String),
    /// The simulator or model failed.
    #[error("simulator: {0}")]
    Sim(String),
    /// The controller skipped a tick or the run fell or faulted.
    #[error("run: {0}")]
    Run(String),
}

fn sim_err<E: std::fmt::Display>(e: E) -> GenerateError {
    GenerateError::Sim(e.to_string())
}

/// The planner config of the walk (`baselines/config/walk.toml`).
pub fn walk_config() -> Result<PlannerConfig, GenerateError> {
    toml::from_str(WALK_TOML).map_err(|e| GenerateError::Config(e.to_string()))
}

/// The estimate of a simulator state (ground truth), robot time `t_ns` (as `faithful/core.rs`).
pub fn estimate_of(chart: &SdkChart, s: &SimState, t_ns: u64, seq: u64) -> EstimatedState {
    let mut e = EstimatedState::default();
    let (q, v) = sdk_state(chart, s);
    e.set_from_qv(&q, &v);
    e.contact_mask = s.contact_mask;
    e.robot_time_ns = t_ns;
    e.header.seq = seq;
    e
}

/// (q, v) of a simulator state in the topic layout (SDK joints).
pub fn sdk_state(chart: &SdkChart, s: &SimState) -> ([f64; robot::NQ], [f64; robot::NV]) {
    (chart.q_from_model(s.q.as_slice()), chart.v_from_model(s.v.as_slice()))
}

/// The in-process command as the simulator's motor command (as `faithful/core.rs`).
pub fn to_sim(c: &centroidal::Command) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..NUM_MOTORS {
        m.motors[i] = MotorTarget { q: c.q[i], dq: c.dq[i], tau: c.tau[i], kp: c.kp[i], kd: c.kd[i] };
    }
    m
}

/// The debounced contact mask and its events (the rule of `planner::SimRollout`'s recorder).
struct Debouncer {
    mode: u8,
    pending: [u32; NUM_LEGS],
    first_tick: [u64; NUM_LEGS],
    before: [([f64; robot::NQ], [f64; robot::NV]); NUM_LEGS],
}

impl Debouncer {
    /// Feeds the raw mask after step `tick`; `x_before` is the state before that step, `x_after`
    /// after it. Returns the events confirmed by this step.
    fn observe(&mut self, tick: u64, raw: u8, x_before: &([f64; 19], [f64; 18]), x_after: &([f64; 19], [f64; 18]), dt: f64, out: &mut Vec<Event>) {
        for f in 0..NUM_LEGS {
            if (raw ^ self.mode) >> f & 1 == 1 {
                if self.pending[f] == 0 {
                    self.first_tick[f] = tick;
                    self.before[f] = *x_before;
                }
                self.pending[f] += 1;
                if self.pending[f] >= DEBOUNCE_TICKS {
                    let kind = if self.mode >> f & 1 == 1 { ContactKind::Liftoff } else { ContactKind::Touchdown };
                    self.mode ^= 1 << f;
                    self.pending[f] = 0;
                    out.push(Event {
                        foot: f as u8,
                        kind,
                        tick: self.first_tick[f],
                        confirmed_tick: tick,
                        t: self.first_tick[f] as f64 * dt,
                        q_minus: self.before[f].0.to_vec(),
                        v_minus: self.before[f].1.to_vec(),
                        q_plus: x_after.0.to_vec(),
                        v_plus: x_after.1.to_vec(),
                    });
                }
            } else {
                self.pending[f] = 0;
            }
        }
    }
}

/// Runs the walk for `duration_s` (a multiple of 10 ms) and converts it into knots.
pub fn generate(duration_s: f64) -> Result<GaitReference, GenerateError> {
    let cfg = walk_config()?;
    let params = SimParams::default();
    let mut sim = Simulator::a1(params).map_err(sim_err)?;
    let dt = sim.params().dt;
    let knot_dt = TICKS_PER_KNOT as f64 * dt;
    let knots_n = (duration_s / knot_dt).round();
    if !(duration_s.is_finite() && knots_n >= 1.0 && (knots_n * knot_dt - duration_s).abs() < 1e-9) {
        return Err(GenerateError::Duration(duration_s));
    }
    let knots_n = knots_n as usize;
    let chart = SdkChart::new(sim.motor_map());
    let start = sim.stand_state(&robot::STAND_POSE, 0.0).map_err(sim_err)?;
    let dt_ns = (dt * 1e9).round() as u64;
    let ground = sim.params().contact.ground_height;
    let mut planner = BaselinePlanner::new(PlannerKind::ConvexMpc, &cfg).map_err(sim_err)?;

    let mut s = start.clone();
    let mut deb = Debouncer { mode: s.contact_mask, pending: [0; NUM_LEGS], first_tick: [0; NUM_LEGS], before: [([0.0; 19], [0.0; 18]); NUM_LEGS] };
    let mut knots = Vec::with_capacity(knots_n);
    let mut tick = 0u64;
    for k in 0..knots_n {
        let x0 = sdk_state(&chart, &s);
        let mut kn = Knot {
            k: k as u32,
            t: k as f64 * knot_dt,
            q: x0.0.to_vec(),
            v: x0.1.to_vec(),
            u: vec![0.0; NUM_MOTORS],
            mask: deb.mode,
            raw_mask: s.contact_mask,
            grf: [[0.0; 3]; 4],
            events: Vec::new(),
        };
        let mut u_sum = [0.0; NUM_MOTORS];
        let mut f_sum = [[0.0; 3]; 4];
        for _ in 0..TICKS_PER_KNOT {
            let before = sdk_state(&chart, &s);
            let est = estimate_of(&chart, &s, tick * dt_ns, tick + 1);
            let cmd = planner.step(&est).map_err(|e| GenerateError::Run(format!("tick {tick}: {e}")))?;
            if cmd.fallback {
                return Err(GenerateError::Run(format!("tick {tick}: the controller fell back to standing")));
            }
            let r = sim.step(&mut s, &to_sim(&cmd)).map_err(sim_err)?;
            if let Some(f) = &r.fault {
                return Err(GenerateError::Run(format!("tick {tick}: simulator fault {f:?}")));
            }
            for i in 0..NUM_MOTORS {
                u_sum[i] += r.applied_torque[i];
            }
            for (f, c) in f_sum.iter_mut().zip(&r.contact_force) {
                for a in 0..3 {
                    f[a] += c[a];
                }
            }
            let raw = r.contact_mask;
            let after = sdk_state(&chart, &s);
            deb.observe(tick, raw, &before, &after, dt, &mut kn.events);
            let p = s.base_position();
            let q = s.base_rotation();
            if robot::fall::fell(&[p.x, p.y, p.z], &[q.i, q.j, q.k, q.w], ground) {
                return Err(GenerateError::Run(format!("the walk fell at tick {tick}")));
            }
            tick += 1;
        }
        let n = TICKS_PER_KNOT as f64;
        kn.u = u_sum.iter().map(|x| x / n).collect();
        kn.grf = f_sum.map(|f| f.map(|x| x / n));
        knots.push(kn);
    }
    let xt = sdk_state(&chart, &s);
    let terminal = Terminal { t: knots_n as f64 * knot_dt, q: xt.0.to_vec(), v: xt.1.to_vec(), mask: deb.mode };

    // The hold input: stand torques at the start pose on four feet.
    let model = sim.model().clone();
    let mut data = dynamics::Data::new(&model);
    let tau = dynamics::stand_torques(&model, &mut data, &start.q, dynamics::StanceSet::ALL4).map_err(sim_err)?;
    let hold_u = chart.input_from_model(&SVector::<f64, NUM_MOTORS>::from_fn(|i, _| tau[6 + i]));

    // The phase table: the scheduler's swing intervals (sampled at the tick grid, where the
    // controller evaluates it), and the measured ones from the events.
    let settings = cfg.settings(PlannerKind::ConvexMpc).map_err(sim_err)?;
    let gait = Gait::new(settings.gait);
    let total_ticks = tick;
    let mut swing_schedule = vec![Vec::new(); NUM_LEGS];
    for (leg, table) in swing_schedule.iter_mut().enumerate() {
        let mut open: Option<f64> = None;
        for t in 0..=total_ticks {
            let time = t as f64 * dt;
            let swing = t < total_ticks && !gait.leg(leg, time).is_stance();
            match (open, swing) {
                (None, true) => open = Some(time),
                (Some(a), false) => {
                    table.push([a, time]);
                    open = None;
                }
                _ => {}
            }
        }
    }
    let duration = knots_n as f64 * knot_dt;
    let mut swing_measured = vec![Vec::new(); NUM_LEGS];
    let mut lift: [Option<f64>; NUM_LEGS] = [None; NUM_LEGS];
    for e in knots.iter().flat_map(|k| &k.events) {
        let f = e.foot as usize;
        match e.kind {
            ContactKind::Liftoff => lift[f] = Some(e.t),
            ContactKind::Touchdown => {
                if let Some(a) = lift[f].take() {
                    swing_measured[f].push([a, e.t]);
                }
            }
        }
    }
    for (f, l) in lift.iter().enumerate() {
        if let Some(a) = l {
            swing_measured[f].push([*a, duration]);
        }
    }

    let meta = Meta {
        schema_version: SCHEMA_VERSION,
        source: "convex_walk without perturbation: centroidal Convex MPC (baselines::BaselinePlanner, baselines/config/walk.toml) with the leg control in-process on sim::Simulator at nominal SimParams; ground-truth state as the estimate, no sensor noise".into(),
        command: format!("cargo run --release -p gait_reference -- generate --out {} --duration {}", crate::DEFAULT_FILE, duration),
        urdf_fnv1a64: format!("{:016x}", fnv1a64(dynamics::model::A1_URDF.as_bytes())),
        sim: params,
        mu: params.contact.friction,
        sim_dt: dt,
        knot_dt,
        ticks_per_knot: TICKS_PER_KNOT,
        duration_s: duration,
        gait: cfg.gait,
        controller: "Convex MPC (centroidal::PlannerKind::ConvexMpc)".into(),
        debounce_ticks: DEBOUNCE_TICKS,
        mass_kg: model.total_mass(),
        swing_schedule,
        swing_measured,
        hold_u,
        hold_q: chart.q_from_model(start.q.as_slice()).to_vec(),
    };
    let r = GaitReference { meta, knots, terminal };
    r.validate().map_err(|e| GenerateError::Run(format!("the generated reference is invalid: {e}")))?;
    Ok(r)
}
