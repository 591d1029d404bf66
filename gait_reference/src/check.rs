//! The reference's checks (`shared/reference/planner.md` §4), each a boolean with its figures.
//!
//! - **one-knot residual**: from x̂_k (the knot's state, its raw mask, no contact warm start) the
//!   simulator applies û_k as pure feed-forward torque (kp = kd = 0) for one knot; the result is
//!   compared with x̂_{k+1} in the chart (`SdkChart::state_difference`, the tangent at x̂_{k+1}).
//!   Norms: Euclidean over the 18 velocity-tangent entries (base linear m/s and angular rad/s in
//!   the base frame, joint rates rad/s), and Euclidean over the 18 configuration-tangent entries
//!   (m and rad). Pass: median ‖Δv‖ ≤ [`RESIDUAL_DV_MEDIAN_MAX`], max ‖Δv‖ ≤
//!   [`RESIDUAL_DV_MAX`], max ‖Δq‖ ≤ [`RESIDUAL_DQ_MAX`].
//! - **events per stride**: in the steady trot (from `start_s + speed/accel`, the end of the
//!   ramp), strides of one period starting at phase ¼ (between the gait's event phases 0 and ½,
//!   so a late or early event cannot fall in the wrong stride): every foot has exactly one
//!   touchdown and one liftoff in every stride.
//! - **Σ GRF_z over strides**: the mean of Σ_feet GRF_z over the knots of the same whole strides
//!   divided by m·g (m = the model's total mass). Pass: |ratio − 1| ≤ [`GRF_RATIO_TOL`].
//! - **TV-LQR rollout** (`tvlqr_rollout_6s`): gains from [`crate::tvlqr`] (finite-horizon Riccati
//!   on the simulator's one-knot map linearised by finite differences), the law
//!   u = û_k + K_k (x ⊖ x̂_k) at each knot, held as torque; from x̂_0 for 6 s. Pass: as below.
//!   Figures beside it (not in the overall pass): the same with a 0.5 m/s lateral push at 3 s,
//!   the open-loop replay of û (gains zero), and the PD rollout below.
//! - **PD + feed-forward rollout** (`pd_feedforward_rollout_6s`): from x̂_0 the simulator is driven
//!   for 6 s, every tick, by the boards' PD on the reference joints (linearly interpolated
//!   between knots, stance gains `robot::STANCE_KP/KD` on every joint) plus û_k as feed-forward.
//!   Pass: 6 s covered, never fallen by `robot::fall::fell` (trunk height < 0.15 m, |roll| or
//!   |pitch| > 0.8 rad, or a trunk-box corner below the ground — the stack's one fall rule), and
//!   the base never farther than [`ROLLOUT_MAX_BASE_ERROR_M`] from the reference's.

use crate::format::{ContactKind, GaitReference};
use dynamics::chart::SdkChart;
use nalgebra::{DVector, Vector3};
use robot::{NUM_LEGS, NUM_MOTORS};
use serde::Serialize;
use sim::{MotorCommand, MotorTarget, SimState, Simulator};

/// Pass bound on the median one-knot velocity residual, ‖Δv‖₂.
pub const RESIDUAL_DV_MEDIAN_MAX: f64 = 0.01;
/// Pass bound on the largest one-knot velocity residual, ‖Δv‖₂.
pub const RESIDUAL_DV_MAX: f64 = 0.5;
/// Pass bound on the largest one-knot configuration residual, ‖Δq‖₂.
pub const RESIDUAL_DQ_MAX: f64 = 0.01;
/// Pass bound on |Σ GRF_z / (m g) − 1| over whole steady strides.
pub const GRF_RATIO_TOL: f64 = 0.02;
/// Length of the tracking rollout, s.
pub const ROLLOUT_S: f64 = 6.0;
/// Pass bound on the rollout's largest base position distance to the reference, m ("walks" the
/// reference: standing still, drifting off or walking backwards without falling does not pass).
pub const ROLLOUT_MAX_BASE_ERROR_M: f64 = 0.15;

/// One-knot residual.
#[derive(Debug, Clone, Serialize)]
pub struct Residual {
    /// Passed.
    pub pass: bool,
    /// Knot transitions compared.
    pub knots: usize,
    /// The norm used.
    pub norm: &'static str,
    /// Median ‖Δv‖₂.
    pub median_dv: f64,
    /// 95th percentile ‖Δv‖₂.
    pub p95_dv: f64,
    /// Largest ‖Δv‖₂.
    pub max_dv: f64,
    /// Knot of the largest.
    pub max_dv_knot: usize,
    /// Median ‖Δq‖₂.
    pub median_dq: f64,
    /// Largest ‖Δq‖₂.
    pub max_dq: f64,
    /// Median of ‖v_{k+1} − v_k‖₂ in the reference itself (the scale the residual is small against).
    pub median_knot_dv: f64,
}

/// Events per foot per stride.
#[derive(Debug, Clone, Serialize)]
pub struct EventsPerStride {
    /// Passed.
    pub pass: bool,
    /// Start of the first stride counted, s.
    pub steady_from_s: f64,
    /// Whole strides counted.
    pub strides: usize,
    /// (stride, foot) pairs with exactly one touchdown and one liftoff.
    pub foot_strides_ok: usize,
    /// Fewest events of one foot in one stride.
    pub min_events: usize,
    /// Most events of one foot in one stride.
    pub max_events: usize,
    /// Events over the whole file.
    pub total_events: usize,
}

/// Σ GRF_z over strides.
#[derive(Debug, Clone, Serialize)]
pub struct GrfBalance {
    /// Passed.
    pub pass: bool,
    /// Mass used, kg.
    pub mass_kg: f64,
    /// Mean Σ GRF_z / (m g) over the steady strides.
    pub ratio: f64,
    /// Smallest per-stride ratio.
    pub min_stride_ratio: f64,
    /// Largest per-stride ratio.
    pub max_stride_ratio: f64,
    /// Strides used.
    pub strides: usize,
}

/// The tracking rollout.
#[derive(Debug, Clone, Serialize)]
pub struct Rollout {
    /// Passed.
    pub pass: bool,
    /// Control law.
    pub law: &'static str,
    /// Rolled out, s.
    pub duration_s: f64,
    /// Fell (`robot::fall::fell`).
    pub fell: bool,
    /// Time of the fall, s.
    pub fell_at_s: Option<f64>,
    /// Largest base position distance to the reference, m.
    pub max_base_position_error_m: f64,
    /// Base position distance at the end, m.
    pub final_base_position_error_m: f64,
    /// Forward (x) distance walked, m.
    pub distance_x_m: f64,
    /// Forward distance of the reference over the same time, m.
    pub reference_distance_x_m: f64,
}

/// Everything `check` found.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// All checks passed.
    pub pass: bool,
    /// Schema version of the file.
    pub schema_version: u32,
    /// Knots.
    pub knots: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// One-knot residual.
    pub one_knot_residual: Residual,
    /// Two events per foot per stride.
    pub events_per_stride: EventsPerStride,
    /// Σ GRF_z ≈ m g.
    pub grf_over_strides: GrfBalance,
    /// The time-varying LQR rollout from x̂_0, 6 s (the rollout check).
    pub tvlqr_rollout_6s: Rollout,
    /// LQR weights of the gains.
    pub tvlqr_weights: crate::tvlqr::Weights,
    /// Figure only (not in `pass`): the same law with a lateral push of
    /// [`PUSH_MPS`] at [`PUSH_AT_S`] (steady trot).
    pub tvlqr_push_rollout_6s: Rollout,
    /// Figure only (not in `pass`): the open-loop replay of û from x̂_0 (all gains zero), to show
    /// what the feedback does.
    pub open_loop_replay: Rollout,
    /// Figure only (not in `pass`): joint PD (stance gains) on the reference joints plus û.
    pub pd_feedforward_rollout_6s: Rollout,
    /// What the checks are not.
    pub notes: &'static str,
}

/// Lateral push of the push figure, m/s (world y).
pub const PUSH_MPS: f64 = 0.5;
/// Time of the push figure's push, s.
pub const PUSH_AT_S: f64 = 3.0;

/// Why a check could not run.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CheckError(pub String);

fn err<E: std::fmt::Display>(e: E) -> CheckError {
    CheckError(e.to_string())
}

fn median(v: &mut [f64]) -> f64 {
    robot::stats::median(v).unwrap_or(f64::NAN)
}

fn sim_state(chart: &SdkChart, q: &[f64], v: &[f64], mask: u8) -> SimState {
    let qa: [f64; robot::NQ] = q.try_into().expect("validated");
    let va: [f64; robot::NV] = v.try_into().expect("validated");
    let mut s = SimState::at_rest(DVector::from_column_slice(chart.q_to_model(&qa).as_slice()));
    s.v.copy_from_slice(chart.v_to_model(&va).as_slice());
    s.contact_mask = mask;
    s
}

fn arr<const N: usize>(x: &[f64]) -> [f64; N] {
    x.try_into().expect("validated")
}

/// The one-knot residual.
pub fn one_knot_residual(r: &GaitReference) -> Result<Residual, CheckError> {
    let mut sim = Simulator::a1(r.meta.sim).map_err(err)?;
    let chart = SdkChart::new(sim.motor_map());
    let n = r.knots.len();
    let (mut dvs, mut dqs, mut steps) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut max_dv, mut max_dv_knot) = (0.0f64, 0usize);
    for (k, kn) in r.knots.iter().enumerate() {
        let (qn, vn) = match r.knots.get(k + 1) {
            Some(next) => (&next.q, &next.v),
            None => (&r.terminal.q, &r.terminal.v),
        };
        let mut s = sim_state(&chart, &kn.q, &kn.v, kn.raw_mask);
        let cmd = MotorCommand::torques(&arr::<NUM_MOTORS>(&kn.u));
        for _ in 0..r.meta.ticks_per_knot {
            sim.step(&mut s, &cmd).map_err(err)?;
        }
        let (qs, vs) = (chart.q_from_model(s.q.as_slice()), chart.v_from_model(s.v.as_slice()));
        let d = chart.state_difference(&arr(qn), &arr(vn), &qs, &vs).map_err(err)?;
        let dq = d[..18].iter().map(|x| x * x).sum::<f64>().sqrt();
        let dv = d[18..].iter().map(|x| x * x).sum::<f64>().sqrt();
        let dv = if dv.is_finite() { dv } else { f64::INFINITY };
        if dv > max_dv || !dv.is_finite() {
            max_dv = dv;
            max_dv_knot = k;
        }
        dvs.push(dv);
        dqs.push(if dq.is_finite() { dq } else { f64::INFINITY });
        steps.push(vn.iter().zip(&kn.v).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt());
    }
    let max_dq = dqs.iter().cloned().fold(0.0, f64::max);
    let p95_dv = robot::stats::percentile(&mut dvs.clone(), 0.95).unwrap_or(f64::NAN);
    let median_dv = median(&mut dvs);
    let median_dq = median(&mut dqs);
    let median_knot_dv = median(&mut steps);
    Ok(Residual {
        pass: median_dv <= RESIDUAL_DV_MEDIAN_MAX && max_dv <= RESIDUAL_DV_MAX && max_dq <= RESIDUAL_DQ_MAX,
        knots: n,
        norm: "Euclidean norm of the 18 velocity-tangent entries (dv) and of the 18 configuration-tangent entries (dq) of sim(x_k, u_k) ⊖ x_{k+1} (SdkChart::state_difference)",
        median_dv,
        p95_dv,
        max_dv,
        max_dv_knot,
        median_dq,
        max_dq,
        median_knot_dv,
    })
}

/// The steady strides as knot ranges [a, b): from the end of the speed ramp, one period long,
/// starting at gait phase ¼.
pub fn steady_strides(r: &GaitReference) -> Vec<(usize, usize)> {
    let g = &r.meta.gait;
    let steady = g.start_s + g.speed_mps.abs() / g.accel_mps2;
    let per = (g.period_s / r.meta.knot_dt).round() as usize;
    let mut n = ((steady - g.start_s) / g.period_s - 0.25).ceil().max(0.0);
    let mut out = Vec::new();
    loop {
        let a_s = g.start_s + (n + 0.25) * g.period_s;
        let a = (a_s / r.meta.knot_dt).round() as usize;
        if a + per > r.knots.len() {
            return out;
        }
        out.push((a, a + per));
        n += 1.0;
    }
}

/// Two events per foot per stride.
pub fn events_per_stride(r: &GaitReference) -> EventsPerStride {
    let strides = steady_strides(r);
    let (mut ok, mut min_e, mut max_e) = (0, usize::MAX, 0);
    for &(a, b) in &strides {
        for f in 0..NUM_LEGS as u8 {
            let mut td = 0;
            let mut lo = 0;
            // Events by the tick where they began, so an event confirmed across a stride boundary
            // counts where it happened.
            for e in r.events().filter(|e| e.foot == f) {
                let k = (e.tick / r.meta.ticks_per_knot as u64) as usize;
                if (a..b).contains(&k) {
                    match e.kind {
                        ContactKind::Touchdown => td += 1,
                        ContactKind::Liftoff => lo += 1,
                    }
                }
            }
            ok += (td == 1 && lo == 1) as usize;
            min_e = min_e.min(td + lo);
            max_e = max_e.max(td + lo);
        }
    }
    let total = strides.len() * NUM_LEGS;
    EventsPerStride {
        pass: !strides.is_empty() && ok == total,
        steady_from_s: strides.first().map_or(f64::NAN, |s| s.0 as f64 * r.meta.knot_dt),
        strides: strides.len(),
        foot_strides_ok: ok,
        min_events: if strides.is_empty() { 0 } else { min_e },
        max_events: max_e,
        total_events: r.events().count(),
    }
}

/// Σ GRF_z over whole strides against m·g.
pub fn grf_over_strides(r: &GaitReference) -> GrfBalance {
    let strides = steady_strides(r);
    let weight = r.meta.mass_kg * robot::GRAVITY;
    let fz = |k: usize| r.knots[k].grf.iter().map(|f| f[2]).sum::<f64>();
    let (mut sum, mut count, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
    for &(a, b) in &strides {
        let s: f64 = (a..b).map(fz).sum();
        let ratio = s / (b - a) as f64 / weight;
        lo = lo.min(ratio);
        hi = hi.max(ratio);
        sum += s;
        count += b - a;
    }
    let ratio = if count > 0 { sum / count as f64 / weight } else { f64::NAN };
    GrfBalance {
        pass: count > 0 && (ratio - 1.0).abs() <= GRF_RATIO_TOL,
        mass_kg: r.meta.mass_kg,
        ratio,
        min_stride_ratio: lo,
        max_stride_ratio: hi,
        strides: strides.len(),
    }
}

/// Rolls the simulator out from x̂_0 for 6 s (or the file) under `policy(tick, knot, tick in
/// knot, state) -> command`, judging falls and the base's distance to the reference.
fn rollout<F>(r: &GaitReference, law: &'static str, push: Option<(usize, [f64; 3])>, mut policy: F) -> Result<Rollout, CheckError>
where
    F: FnMut(usize, usize, &SimState, &SdkChart) -> Result<MotorCommand, CheckError>,
{
    let mut sim = Simulator::a1(r.meta.sim).map_err(err)?;
    let chart = SdkChart::new(sim.motor_map());
    let ground = r.meta.sim.contact.ground_height;
    let k0 = &r.knots[0];
    let mut s = sim_state(&chart, &k0.q, &k0.v, k0.raw_mask);
    let per = r.meta.ticks_per_knot as usize;
    let ticks = ((ROLLOUT_S / r.meta.sim_dt).round() as usize).min(r.knots.len() * per);
    let (mut fell_at, mut max_err, mut final_err) = (None, 0.0f64, 0.0);
    let p0 = Vector3::new(k0.q[0], k0.q[1], k0.q[2]);
    for n in 0..ticks {
        let (k, j) = (n / per, n % per);
        if let Some((tick, dv)) = push.filter(|p| p.0 == n) {
            // A push: the base's world velocity changes by dv (v holds it in the base frame).
            let b = s.base_rotation().inverse() * Vector3::from(dv);
            for a in 0..3 {
                s.v[a] += b[a];
            }
            let _ = tick;
        }
        let cmd = policy(k, j, &s, &chart)?;
        sim.step(&mut s, &cmd).map_err(err)?;
        // Reference at the end of this tick.
        let (qa, _) = state_at(r, k);
        let (qb, _) = state_at(r, k + 1);
        let w1 = (j + 1) as f64 / per as f64;
        let pref = Vector3::from_fn(|a, _| qa[a] + w1 * (qb[a] - qa[a]));
        let p = s.base_position();
        let e = (p - pref).norm();
        max_err = max_err.max(e);
        final_err = e;
        let q = s.base_rotation();
        if robot::fall::fell(&[p.x, p.y, p.z], &[q.i, q.j, q.k, q.w], ground) {
            fell_at = Some((n + 1) as f64 * r.meta.sim_dt);
            break;
        }
    }
    let done = ticks as f64 * r.meta.sim_dt;
    let (qe, _) = state_at(r, ticks / per);
    Ok(Rollout {
        pass: fell_at.is_none() && done >= ROLLOUT_S - 1e-9 && max_err <= ROLLOUT_MAX_BASE_ERROR_M,
        law,
        duration_s: fell_at.unwrap_or(done),
        fell: fell_at.is_some(),
        fell_at_s: fell_at,
        max_base_position_error_m: max_err,
        final_base_position_error_m: final_err,
        distance_x_m: s.base_position().x - p0.x,
        reference_distance_x_m: qe[0] - p0.x,
    })
}

fn state_at(r: &GaitReference, k: usize) -> (&[f64], &[f64]) {
    match r.knots.get(k) {
        Some(kn) => (&kn.q, &kn.v),
        None => (&r.terminal.q, &r.terminal.v),
    }
}

/// Joint PD on the reference plus its torques as feed-forward, from x̂_0, for 6 s (or the file).
pub fn pd_feedforward_rollout(r: &GaitReference) -> Result<Rollout, CheckError> {
    let per = r.meta.ticks_per_knot as usize;
    let law = "board PD (robot::STANCE_KP/KD on every joint) on the reference joints, linear between knots, plus u_k feed-forward";
    rollout(r, law, None, |k, j, _s, _chart| {
        let w = j as f64 / per as f64;
        let (qa, va) = state_at(r, k);
        let (qb, vb) = state_at(r, k + 1);
        let mut cmd = MotorCommand::ZERO;
        for i in 0..NUM_MOTORS {
            cmd.motors[i] = MotorTarget {
                q: qa[7 + i] + w * (qb[7 + i] - qa[7 + i]),
                dq: va[6 + i] + w * (vb[6 + i] - va[6 + i]),
                tau: r.knots[k].u[i],
                kp: robot::STANCE_KP[i % 3],
                kd: robot::STANCE_KD[i % 3],
            };
        }
        Ok(cmd)
    })
}

/// The time-varying LQR rollout: gains from [`crate::tvlqr::gains`] with `w` over the rollout's
/// knots, then [`rollout_with_gains`].
pub fn tvlqr_rollout(r: &GaitReference, w: &crate::tvlqr::Weights) -> Result<Rollout, CheckError> {
    let knots = ((ROLLOUT_S / r.meta.knot_dt).round() as usize).min(r.knots.len());
    let ks = crate::tvlqr::gains(r, knots, w).map_err(CheckError)?;
    rollout_with_gains(r, &ks, None)
}

/// The law u = û_k + K_k (x ⊖ x̂_k) at each knot's first tick, held as pure torque for the knot
/// (all-zero gains: the open-loop replay of û). `push`: (knot, base velocity change in the world
/// frame applied to the plant at that knot's first tick, m/s).
pub fn rollout_with_gains(r: &GaitReference, ks: &[crate::tvlqr::Gain], push: Option<(usize, [f64; 3])>) -> Result<Rollout, CheckError> {
    let mut held = MotorCommand::ZERO;
    let law = if ks.iter().all(|k| k.iter().all(|x| *x == 0.0)) {
        "open-loop replay: u = u_k (all gains zero), held 10 ms as pure torque"
    } else {
        "time-varying LQR on the simulator's finite-difference one-knot map (gait_reference::tvlqr): u = u_k + K_k (x - x_k) at each knot, held 10 ms as pure torque"
    };
    let per = r.meta.ticks_per_knot as usize;
    rollout(r, law, push.map(|(k, dv)| (k * per, dv)), |k, j, s, chart| {
        if j == 0 {
            let kn = &r.knots[k];
            let (q, v) = (chart.q_from_model(s.q.as_slice()), chart.v_from_model(s.v.as_slice()));
            let d = chart.state_difference(&arr(&kn.q), &arr(&kn.v), &q, &v).map_err(err)?;
            let gain = ks.get(k).ok_or_else(|| CheckError(format!("no gain for knot {k}")))?;
            let du = gain * nalgebra::SVector::<f64, 36>::from_column_slice(&d);
            let u: [f64; NUM_MOTORS] = std::array::from_fn(|i| kn.u[i] + du[i]);
            held = MotorCommand::torques(&u);
        }
        Ok(held)
    })
}

/// All checks of a validated reference.
pub fn check(r: &GaitReference) -> Result<CheckReport, CheckError> {
    r.validate().map_err(err)?;
    let one_knot_residual = one_knot_residual(r)?;
    let events_per_stride = events_per_stride(r);
    let grf_over_strides = grf_over_strides(r);
    let pd_feedforward_rollout_6s = pd_feedforward_rollout(r)?;
    let w = crate::tvlqr::Weights::default();
    let knots = ((ROLLOUT_S / r.meta.knot_dt).round() as usize).min(r.knots.len());
    let ks = crate::tvlqr::gains(r, knots, &w).map_err(CheckError)?;
    let tvlqr_rollout_6s = rollout_with_gains(r, &ks, None)?;
    let push_knot = (PUSH_AT_S / r.meta.knot_dt).round() as usize;
    let tvlqr_push_rollout_6s = rollout_with_gains(r, &ks, Some((push_knot, [0.0, PUSH_MPS, 0.0])))?;
    let open_loop_replay = rollout_with_gains(r, &vec![crate::tvlqr::Gain::zeros(); knots], None)?;
    Ok(CheckReport {
        pass: one_knot_residual.pass && events_per_stride.pass && grf_over_strides.pass && tvlqr_rollout_6s.pass,
        schema_version: r.meta.schema_version,
        knots: r.knots.len(),
        duration_s: r.meta.duration_s,
        one_knot_residual,
        events_per_stride,
        grf_over_strides,
        tvlqr_rollout_6s,
        tvlqr_weights: w,
        tvlqr_push_rollout_6s,
        open_loop_replay,
        pd_feedforward_rollout_6s,
        notes: "the TV-LQR gains linearise the simulator's one-knot map by finite differences (contacts inside the map), not the planner's A1 hybrid model with saltation matrices; the law is evaluated once per knot and held as pure torque",
    })
}
