//! The reference file: JSON, one object `{ meta, knots, terminal }`.
//!
//! Conventions (those of the `Trajectory` topic's knots, `msgs`):
//! - knot k covers simulator ticks `[k·n, (k+1)·n)` with n = `meta.ticks_per_knot` (10 at 1 ms),
//!   time `t = k · meta.knot_dt`;
//! - `q` (19) = [base position (world), quaternion (x, y, z, w), 12 joints in SDK order] and `v`
//!   (18) = [base linear velocity (base frame), base angular velocity (base frame), 12 joint
//!   rates in SDK order]: the state at the knot's first tick (ground truth);
//! - `u` (12, SDK order): mean over the knot's ticks of the torque the simulator's motors applied
//!   (`StepReport::applied_torque`: feed-forward + board PD, after saturation);
//! - `mask`: the debounced contact mask at the knot's first tick (bit i = SDK leg i, as
//!   `EstimatedState.contact_mask`); a foot's bit follows the simulator's raw mask once the new
//!   value has held `meta.debounce_ticks` steps (the rule of `planner::SimRollout`);
//! - `events`: the mask changes confirmed in the knot's ticks, so that
//!   `mask_{k+1} = mask_k XOR (feet of knot k's events)`;
//! - `grf` (4 × 3, SDK leg order): mean contact force on each foot over the knot, world frame, N.

use serde::{Deserialize, Serialize};

/// Version of the file layout; bumped on any change of field meaning.
pub const SCHEMA_VERSION: u32 = 1;

/// The whole reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitReference {
    /// What the knots are and how they were made.
    pub meta: Meta,
    /// The knots, uniform in time.
    pub knots: Vec<Knot>,
    /// The state at the end of the last knot.
    pub terminal: Terminal,
}

/// How the reference was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// The source run in words.
    pub source: String,
    /// Command that regenerates this file.
    pub command: String,
    /// FNV-1a 64 of the URDF text the model was built from (`dynamics::A1_URDF`), hex.
    pub urdf_fnv1a64: String,
    /// Simulator parameters of the run (μ = `contact.friction`, `dt`).
    pub sim: sim::SimParams,
    /// Friction coefficient μ (copy of `sim.contact.friction`).
    pub mu: f64,
    /// Simulator step, s (copy of `sim.dt`).
    pub sim_dt: f64,
    /// Knot interval, s.
    pub knot_dt: f64,
    /// Simulator ticks per knot.
    pub ticks_per_knot: u32,
    /// Recorded duration, s (= knots · knot_dt).
    pub duration_s: f64,
    /// The gait (the `[gait]` table of `baselines/config/walk.toml`).
    pub gait: baselines::planner::GaitConfig,
    /// The controller that produced it.
    pub controller: String,
    /// Debounce of the contact mask, ticks.
    pub debounce_ticks: u32,
    /// Robot mass of the model, kg.
    pub mass_kg: f64,
    /// Scheduled swing intervals per foot (SDK order), s: the gait's phase table, for timing
    /// pushes ("foot i in swing"). Only intervals that start inside the recording.
    pub swing_schedule: Vec<Vec<[f64; 2]>>,
    /// Measured swing intervals per foot (liftoff → touchdown of the debounced mask, event
    /// times), s; an interval still open at the end ends at `duration_s`.
    pub swing_measured: Vec<Vec<[f64; 2]>>,
    /// Hold input for padding beyond the end: stand torques of the stand pose on four feet
    /// (`dynamics::stand_torques`), SDK order, N·m.
    pub hold_u: [f64; 12],
    /// The stand pose the hold input belongs to (q, 19, topic layout) at rest.
    pub hold_q: Vec<f64>,
}

/// Touchdown or liftoff.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// The foot's bit went 0 → 1.
    Touchdown,
    /// The foot's bit went 1 → 0.
    Liftoff,
}

/// One confirmed change of a foot's debounced contact bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// SDK leg index.
    pub foot: u8,
    /// What happened.
    pub kind: ContactKind,
    /// Simulator step (0-based, global) whose step first showed the new raw contact state; the
    /// event time is `tick · sim_dt`.
    pub tick: u64,
    /// Step that confirmed it (debounce).
    pub confirmed_tick: u64,
    /// Event time, s (`tick · sim_dt`).
    pub t: f64,
    /// State before step `tick` (q 19, v 18 as the knots).
    pub q_minus: Vec<f64>,
    /// See `q_minus`.
    pub v_minus: Vec<f64>,
    /// State after step `confirmed_tick`.
    pub q_plus: Vec<f64>,
    /// See `q_plus`.
    pub v_plus: Vec<f64>,
}

/// One knot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knot {
    /// Knot index.
    pub k: u32,
    /// Time of the knot's first tick, s.
    pub t: f64,
    /// Configuration at `t` (19).
    pub q: Vec<f64>,
    /// Velocity at `t` (18).
    pub v: Vec<f64>,
    /// Mean applied joint torque over the knot, SDK order (12).
    pub u: Vec<f64>,
    /// Debounced contact mask at `t`.
    pub mask: u8,
    /// Raw simulator contact mask at `t` (after the previous step).
    pub raw_mask: u8,
    /// Mean foot forces over the knot, world frame (4 × 3).
    pub grf: [[f64; 3]; 4],
    /// Contact events confirmed in this knot's ticks.
    pub events: Vec<Event>,
}

/// The final state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terminal {
    /// Time, s.
    pub t: f64,
    /// Configuration (19).
    pub q: Vec<f64>,
    /// Velocity (18).
    pub v: Vec<f64>,
    /// Debounced mask.
    pub mask: u8,
}

/// A file that is not a valid reference.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// Not readable.
    #[error("io: {0}")]
    Io(#[from] std::io::Error),
    /// Not JSON of this layout.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// A field violates the layout.
    #[error("{0}")]
    Invalid(String),
}

fn bad<T>(s: String) -> Result<T, FormatError> {
    Err(FormatError::Invalid(s))
}

fn finite(name: &str, x: &[f64]) -> Result<(), FormatError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(i) => bad(format!("{name}[{i}] is not finite")),
        None => Ok(()),
    }
}

fn state(name: &str, q: &[f64], v: &[f64]) -> Result<(), FormatError> {
    if q.len() != robot::NQ || v.len() != robot::NV {
        return bad(format!("{name}: q must have {} entries and v {}", robot::NQ, robot::NV));
    }
    finite(&format!("{name}.q"), q)?;
    finite(&format!("{name}.v"), v)?;
    let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6]).sqrt();
    if (n - 1.0).abs() > 1e-6 {
        return bad(format!("{name}: quaternion norm {n}"));
    }
    Ok(())
}

impl GaitReference {
    /// JSON text of the reference (deterministic: serde_json writes the shortest round-trip
    /// representation of each f64).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a reference always serialises") + "\n"
    }

    /// Parses and validates.
    pub fn from_json(s: &str) -> Result<Self, FormatError> {
        let r: Self = serde_json::from_str(s)?;
        r.validate()?;
        Ok(r)
    }

    /// Reads and validates a file.
    pub fn read(path: &std::path::Path) -> Result<Self, FormatError> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }

    /// Writes the file.
    pub fn write(&self, path: &std::path::Path) -> Result<(), FormatError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(path, self.to_json())?;
        Ok(())
    }

    /// Structural checks: version, sizes, finiteness, unit quaternions, uniform knot times, and
    /// the masks agreeing with the events (`mask_{k+1} = mask_k XOR feet of knot k's events`,
    /// each event's kind matching the bit it flips, its ticks inside the knot).
    pub fn validate(&self) -> Result<(), FormatError> {
        let m = &self.meta;
        if m.schema_version != SCHEMA_VERSION {
            return bad(format!("schema_version {} (this reader knows {SCHEMA_VERSION})", m.schema_version));
        }
        if !(m.knot_dt > 0.0 && m.sim_dt > 0.0) || m.ticks_per_knot == 0 {
            return bad("knot_dt, sim_dt and ticks_per_knot must be positive".into());
        }
        if ((m.ticks_per_knot as f64) * m.sim_dt - m.knot_dt).abs() > 1e-12 {
            return bad("knot_dt must be ticks_per_knot · sim_dt".into());
        }
        if self.knots.is_empty() {
            return bad("no knots".into());
        }
        if (self.knots.len() as f64 * m.knot_dt - m.duration_s).abs() > 1e-9 {
            return bad("duration_s must be knots · knot_dt".into());
        }
        if m.swing_schedule.len() != 4 || m.swing_measured.len() != 4 || m.hold_q.len() != robot::NQ {
            return bad("meta: 4 swing tables per kind and a 19-entry hold_q".into());
        }
        finite("meta.hold_u", &m.hold_u)?;
        let n = m.ticks_per_knot as u64;
        for (i, kn) in self.knots.iter().enumerate() {
            let name = format!("knots[{i}]");
            if kn.k as usize != i || (kn.t - i as f64 * m.knot_dt).abs() > 1e-9 {
                return bad(format!("{name}: index or time off the uniform grid"));
            }
            state(&name, &kn.q, &kn.v)?;
            if kn.u.len() != robot::NUM_MOTORS {
                return bad(format!("{name}: u must have 12 entries"));
            }
            finite(&format!("{name}.u"), &kn.u)?;
            finite(&format!("{name}.grf"), kn.grf.as_flattened())?;
            if kn.mask > 0b1111 || kn.raw_mask > 0b1111 {
                return bad(format!("{name}: mask beyond 4 feet"));
            }
            let mut mask = kn.mask;
            let (lo, hi) = (i as u64 * n, (i as u64 + 1) * n);
            for (j, e) in kn.events.iter().enumerate() {
                let en = format!("{name}.events[{j}]");
                if e.foot > 3 || e.tick > e.confirmed_tick || !(lo..hi).contains(&e.confirmed_tick) {
                    return bad(format!("{en}: foot or ticks out of range"));
                }
                let on = mask >> e.foot & 1 == 1;
                let expect = if on { ContactKind::Liftoff } else { ContactKind::Touchdown };
                if e.kind != expect {
                    return bad(format!("{en}: {:?} of foot {} whose bit is {}", e.kind, e.foot, on as u8));
                }
                state(&format!("{en} minus"), &e.q_minus, &e.v_minus)?;
                state(&format!("{en} plus"), &e.q_plus, &e.v_plus)?;
                mask ^= 1 << e.foot;
            }
            let next = self.knots.get(i + 1).map_or(self.terminal.mask, |k| k.mask);
            if mask != next {
                return bad(format!("{name}: mask {:04b} with its events gives {mask:04b}, the next knot has {next:04b}", kn.mask));
            }
        }
        state("terminal", &self.terminal.q, &self.terminal.v)?;
        if (self.terminal.t - m.duration_s).abs() > 1e-9 {
            return bad("terminal.t must be duration_s".into());
        }
        Ok(())
    }

    /// All events in time order.
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.knots.iter().flat_map(|k| k.events.iter())
    }
}

/// FNV-1a 64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}
