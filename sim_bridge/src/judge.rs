//! The scenario's referee: fall, deviation, foot slip and end-to-end latency, judged on the true
//! state, with the definitions every test and summary of the stack uses.
//!
//! - **fell**: [`robot::fall`] — trunk height < 0.15 m, or |roll| or |pitch| > 0.8 rad, or any
//!   trunk-ground contact (a corner of the trunk's collision box below the ground), at any tick;
//! - **hit ground** (`body_hit_ground`, the paper's Table III column, scored apart from the
//!   uncontrolled states of `fell`): after start-up, some body point of the simulator — a trunk
//!   box corner, a hip, a thigh shoulder or a knee (`sim::contact::body`) — carried a normal
//!   force above the simulator's contact threshold (`contact.force-threshold`) in some step;
//!   `first_body_contact_s` is the robot time of the first such tick. Start-up lasts until the
//!   first tick driven by a valid command: until then the joints are only damped and the robot
//!   may sag onto its knees, as the real A1 does before its controller starts;
//! - **lateral deviation**: base displacement perpendicular to the initial heading;
//! - **foot slip**: horizontal travel of a foot while it is in contact (summed over the run, the
//!   largest foot reported);
//! - **final offset**: horizontal distance of the base from its initial position at the end;
//! - **end-to-end latency**: wall time from publishing a `LowState` to receiving the `LowCmd` that
//!   answers its robot time;
//! - **mean forward speed** over the steady part: base displacement along the initial heading
//!   from the steady part's start to the last tick, over that time. The steady part starts at
//!   [`Judge::with_steady_from_s`] (robot time) or, by default, halfway through the run (a walk
//!   that stands 0.5 s and ramps up for 1 s is steady in its second half);
//! - **lateral drift**: |base displacement perpendicular to the initial heading| at the last tick
//!   (where the robot ended up sideways; the largest excursion is the lateral deviation);
//! - **contact changes after the push**: liftoffs plus touchdowns of the true feet (bits of the
//!   simulator's contact mask that flip between ticks) from the first push on; 0 without a push.
//!   A robot standing through a push that needs no step scores 0; one that steps to recover, the
//!   steps it took (two per step).

use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3};
use msgs::process::resident_with_capacity;
use robot::NUM_LEGS;
use serde::Serialize;
use sim::scenario::FiredEvent;

const LATENCY_SLOTS: usize = 256;

/// Samples of the forward position kept for the default steady part (its start is only known at
/// the end). When full, every other sample is dropped and the stride doubles: bounded memory for
/// any run length, and at 10 s still a sample every 4 ms.
const TRACK_SAMPLES: usize = 4096;

/// What the referee measured.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Verdict {
    /// Fell at any time (see the module docs).
    pub fell: bool,
    /// Largest lateral deviation of the base, m.
    pub max_lateral_dev_m: f64,
    /// Largest accumulated horizontal slip of a foot in contact, m.
    pub max_foot_slip_m: f64,
    /// Horizontal distance of the base from its start at the end, m.
    pub final_offset_m: f64,
    /// Lowest trunk height seen, m.
    pub min_trunk_height_m: f64,
    /// Largest |roll| or |pitch| seen, rad.
    pub max_tilt_rad: f64,
    /// Median LowState → LowCmd latency, µs (0 if none measured).
    pub end_to_end_latency_p50_us: f64,
    /// 99th percentile of the same, µs.
    pub end_to_end_latency_p99_us: f64,
    /// Mean forward speed along the initial heading over the steady part, m/s (0 if that part is
    /// empty).
    pub mean_forward_speed_mps: f64,
    /// Robot time the steady part started, s.
    pub steady_from_s: f64,
    /// |Lateral displacement| from the start at the last tick, m.
    pub lateral_drift_m: f64,
    /// Liftoffs plus touchdowns of the true feet after the first push (0 without a push).
    pub contact_changes_after_push: u64,
    /// The trunk, a hip, a thigh or a knee touched the ground after start-up (module docs).
    pub body_hit_ground: bool,
    /// Robot time of the first such body contact, s (`None`: none).
    pub first_body_contact_s: Option<f64>,
}

/// Accumulates the verdict tick by tick.
pub struct Judge {
    start: Option<(Vector3<f64>, f64)>,
    verdict: Verdict,
    steady_from_ns: Option<u64>,
    /// (robot time, forward displacement) at the explicit steady start.
    steady_start: Option<(u64, f64)>,
    /// (robot time, forward displacement) every `stride` observations, for the default start.
    track: Vec<(u64, f64)>,
    stride: u64,
    observed: u64,
    last: Option<(u64, f64)>,
    pushed: bool,
    /// A tick was driven by a valid command (start-up is over).
    started: bool,
    last_mask: Option<u8>,
    last_feet: [Option<Vector3<f64>>; NUM_LEGS],
    slip: [f64; NUM_LEGS],
    published: [(u64, Option<Instant>); LATENCY_SLOTS],
    latencies_us: Vec<f64>,
}

impl Default for Judge {
    fn default() -> Self {
        Self::new()
    }
}

impl Judge {
    /// A referee with nothing seen yet.
    pub fn new() -> Self {
        Self {
            start: None,
            verdict: Verdict { min_trunk_height_m: f64::INFINITY, ..Default::default() },
            steady_from_ns: None,
            steady_start: None,
            track: resident_with_capacity(TRACK_SAMPLES),
            stride: 1,
            observed: 0,
            last: None,
            pushed: false,
            started: false,
            last_mask: None,
            last_feet: [None; NUM_LEGS],
            slip: [0.0; NUM_LEGS],
            published: [(0, None); LATENCY_SLOTS],
            latencies_us: resident_with_capacity(1 << 16),
        }
    }

    /// A referee whose steady part starts at robot time `t_s` (instead of halfway through the
    /// run). A negative or non-finite time means the default.
    pub fn with_steady_from_s(t_s: f64) -> Self {
        let mut j = Self::new();
        j.steady_from_ns = (t_s.is_finite() && t_s >= 0.0).then(|| (t_s * 1e9).round() as u64);
        j
    }

    /// A scenario event of the tick about to be observed (pushes start the contact count).
    pub fn event(&mut self, e: &FiredEvent) {
        if matches!(e, FiredEvent::Push { .. }) {
            self.pushed = true;
        }
    }

    /// Observe the true state after the tick at robot time `t_ns`: base position and orientation,
    /// foot contact points and the contact mask.
    pub fn observe(&mut self, t_ns: u64, p: Vector3<f64>, rot: &UnitQuaternion<f64>, feet: &[Vector3<f64>; NUM_LEGS], mask: u8) {
        let q = [rot.i, rot.j, rot.k, rot.w];
        let yaw = robot::attitude::yaw(&q);
        let (p0, yaw0) = *self.start.get_or_insert((p, yaw));
        let d = p - p0;
        let lateral = -yaw0.sin() * d.x + yaw0.cos() * d.y;
        let forward = yaw0.cos() * d.x + yaw0.sin() * d.y;
        self.track_forward(t_ns, forward);
        if self.pushed {
            if let Some(m) = self.last_mask {
                self.verdict.contact_changes_after_push += u64::from((m ^ mask).count_ones());
            }
        }
        self.last_mask = Some(mask);
        let v = &mut self.verdict;
        v.max_lateral_dev_m = v.max_lateral_dev_m.max(lateral.abs());
        v.lateral_drift_m = lateral.abs();
        v.final_offset_m = (d.x * d.x + d.y * d.y).sqrt();
        v.min_trunk_height_m = v.min_trunk_height_m.min(p.z);
        let fall = robot::fall::FallCheck::of(&[p.x, p.y, p.z], &q, 0.0);
        v.max_tilt_rad = v.max_tilt_rad.max(fall.tilt_rad);
        if fall.fell() {
            v.fell = true;
        }
        for (i, f) in feet.iter().enumerate() {
            let in_contact = mask >> i & 1 == 1;
            if let (true, Some(last)) = (in_contact, self.last_feet[i]) {
                self.slip[i] += ((f.x - last.x).powi(2) + (f.y - last.y).powi(2)).sqrt();
            }
            self.last_feet[i] = in_contact.then_some(*f);
        }
        v.max_foot_slip_m = self.slip.iter().cloned().fold(0.0, f64::max);
    }

    /// Observe the body points that touched the ground in the tick at robot time `t_ns` (`mask`:
    /// bit i = `sim::contact::body` point i, loaded above the contact threshold in some step of
    /// the tick) and whether a valid command drove that tick (the first one ends start-up).
    pub fn observe_body_contact(&mut self, t_ns: u64, mask: u32, commanded: bool) {
        self.started |= commanded;
        if self.started && mask != 0 && !self.verdict.body_hit_ground {
            self.verdict.body_hit_ground = true;
            self.verdict.first_body_contact_s = Some(t_ns as f64 * 1e-9);
        }
    }

    /// A LowState for robot time `t_ns` was published now.
    pub fn published(&mut self, t_ns: u64, now: Instant) {
        self.published[Self::slot(t_ns)] = (t_ns, Some(now));
    }

    /// A LowCmd answering robot time `t_ns` arrived now.
    pub fn answered(&mut self, t_ns: u64, now: Instant) {
        if let (t, Some(at)) = self.published[Self::slot(t_ns)] {
            if t == t_ns && self.latencies_us.len() < self.latencies_us.capacity() {
                self.latencies_us.push(now.duration_since(at).as_secs_f64() * 1e6);
                // One answer per state: later answers to the same state do not count again.
                self.published[Self::slot(t_ns)].1 = None;
            }
        }
    }

    fn track_forward(&mut self, t_ns: u64, forward: f64) {
        self.last = Some((t_ns, forward));
        if let Some(from) = self.steady_from_ns {
            if t_ns >= from && self.steady_start.is_none() {
                self.steady_start = Some((t_ns, forward));
            }
            return;
        }
        if self.observed % self.stride == 0 {
            if self.track.len() == TRACK_SAMPLES {
                // Keep the samples at multiples of the doubled stride (even positions).
                let mut k = 0;
                self.track.retain(|_| {
                    k += 1;
                    k % 2 == 1
                });
                self.stride *= 2;
            }
            if self.observed % self.stride == 0 {
                self.track.push((t_ns, forward));
            }
        }
        self.observed += 1;
    }

    /// (robot time, forward displacement) where the steady part starts, if it has.
    fn steady_start(&self) -> Option<(u64, f64)> {
        if self.steady_from_ns.is_some() {
            return self.steady_start;
        }
        let (first, _) = *self.track.first()?;
        let (end, _) = self.last?;
        let half = first + (end - first) / 2;
        self.track.iter().find(|(t, _)| *t >= half).copied()
    }

    fn slot(t_ns: u64) -> usize {
        ((t_ns / 1_000_000) as usize) % LATENCY_SLOTS
    }

    /// The verdict so far.
    pub fn verdict(&mut self) -> Verdict {
        let mut v = self.verdict;
        if !v.min_trunk_height_m.is_finite() {
            v.min_trunk_height_m = 0.0;
        }
        if let (Some((t0, x0)), Some((t1, x1))) = (self.steady_start(), self.last) {
            v.steady_from_s = t0 as f64 * 1e-9;
            if t1 > t0 {
                v.mean_forward_speed_mps = (x1 - x0) / ((t1 - t0) as f64 * 1e-9);
            }
        }
        if !self.latencies_us.is_empty() {
            let mut l = self.latencies_us.clone();
            robot::stats::sort(&mut l);
            let at = |q: f64| robot::stats::percentile_sorted(&l, q).unwrap_or(0.0);
            v.end_to_end_latency_p50_us = at(0.5);
            v.end_to_end_latency_p99_us = at(0.99);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn feet() -> [Vector3<f64>; 4] {
        [Vector3::new(0.18, -0.13, 0.0), Vector3::new(0.18, 0.13, 0.0), Vector3::new(-0.18, -0.13, 0.0), Vector3::new(-0.18, 0.13, 0.0)]
    }

    #[test]
    fn standing_still_is_no_fall_no_slip_no_deviation() {
        let mut j = Judge::new();
        for k in 0..10 {
            j.observe(k * MS, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        }
        let v = j.verdict();
        assert!(!v.fell && v.max_lateral_dev_m == 0.0 && v.max_foot_slip_m == 0.0);
    }

    #[test]
    fn low_trunk_tilt_and_sliding_feet_are_detected() {
        let mut j = Judge::new();
        j.observe(0, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        let mut f = feet();
        f[0].y += 0.03; // FR slides 3 cm in contact
        f[1].z = 0.05; // FL in the air moves without counting
        j.observe(MS, Vector3::new(0.0, 0.05, 0.28), &UnitQuaternion::identity(), &f, 0b1101);
        let v = j.verdict();
        assert!((v.max_foot_slip_m - 0.03).abs() < 1e-12 && (v.max_lateral_dev_m - 0.05).abs() < 1e-12 && !v.fell);
    }

    #[test]
    fn each_fall_rule_alone_is_a_fall() {
        // Each pose breaks exactly one part of the rule; the others hold with margin.
        let poses = [
            ("height", 0.14, UnitQuaternion::identity()),
            ("tilt", 0.40, UnitQuaternion::from_euler_angles(0.85, 0.0, 0.0)),
            // Rolled and pitched 0.78 rad (< 0.8) at 0.16 m (> 0.15): a corner of the trunk box is
            // 1 cm below the ground — only the trunk-contact rule sees it.
            ("corner", 0.16, UnitQuaternion::from_euler_angles(0.78, 0.78, 0.0)),
        ];
        for (rule, z, rot) in poses {
            let mut j = Judge::new();
            j.observe(0, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
            assert!(!j.verdict().fell);
            j.observe(MS, Vector3::new(0.0, 0.0, z), &rot, &feet(), 0b1111);
            let v = j.verdict();
            let (roll, pitch, _) = rot.euler_angles();
            let others_hold = match rule {
                "height" => roll.abs().max(pitch.abs()) < 0.8,
                "tilt" => z > 0.15,
                _ => z > 0.15 && roll.abs().max(pitch.abs()) < 0.8,
            };
            assert!(others_hold, "{rule}: the pose must break only its own rule");
            assert!(v.fell, "{rule} alone is not judged a fall: {v:?}");
        }
        // The corner pose is one: a box corner is below the ground.
        let rot = UnitQuaternion::from_euler_angles(0.78, 0.78, 0.0);
        let lowest = [-1.0, 1.0]
            .iter()
            .flat_map(|&a| [-1.0, 1.0].map(move |b| (a, b)))
            .flat_map(|(a, b)| [-1.0, 1.0].map(move |c| (rot * Vector3::new(a * 0.1335, b * 0.097, c * 0.057)).z + 0.16))
            .fold(f64::INFINITY, f64::min);
        assert!(lowest < 0.0, "{lowest}");
    }

    #[test]
    fn body_contact_after_start_up_is_hit_ground_and_is_not_a_fall() {
        let mut j = Judge::new();
        let knees = 0b1111 << 16;
        // Sagging onto the knees while damped before the controller starts: no hit.
        j.observe_body_contact(0, knees, false);
        j.observe(0, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        for k in 1..5 {
            j.observe_body_contact(k * MS, 0, true);
            j.observe(k * MS, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        }
        let v = j.verdict();
        assert!(!v.body_hit_ground && v.first_body_contact_s.is_none(), "{v:?}");
        // A trunk corner touches at 5 ms and a knee at 6 ms (even if that tick is damped: once
        // started, every tick counts), while the base stays high and level: hit ground, no fall.
        j.observe_body_contact(5 * MS, 1 << 3, true);
        j.observe_body_contact(6 * MS, 1 << 17, false);
        j.observe(6 * MS, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        let v = j.verdict();
        assert!(v.body_hit_ground && !v.fell, "{v:?}");
        assert_eq!(v.first_body_contact_s, Some(0.005));
        // In the summary JSON as two keys of their own.
        let json = serde_json::to_value(v).unwrap();
        assert_eq!(json["body_hit_ground"], true);
        assert_eq!(json["first_body_contact_s"], 0.005);
        assert_eq!(serde_json::to_value(Judge::new().verdict()).unwrap()["first_body_contact_s"], serde_json::Value::Null);
    }

    #[test]
    fn latency_pairs_each_state_with_its_first_answer() {
        let mut j = Judge::new();
        let t0 = Instant::now();
        j.published(5_000_000, t0);
        j.answered(5_000_000, t0 + std::time::Duration::from_micros(40));
        j.answered(5_000_000, t0 + std::time::Duration::from_micros(900)); // a repeat answer
        j.answered(6_000_000, t0); // never published
        let v = j.verdict();
        assert!((v.end_to_end_latency_p50_us - 40.0).abs() < 1.0);
        assert!((v.end_to_end_latency_p99_us - 40.0).abs() < 1.0);
    }

    /// Stands 2 s, then moves at 0.3 m/s along the heading (yaw 90°: world +y), 10 s at 1 kHz.
    fn walk(j: &mut Judge) {
        let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        for k in 0..10_000u64 {
            let t = k as f64 * 1e-3;
            let fwd = 0.3 * (t - 2.0).max(0.0);
            // Forward is world +y; a sideways (world −x) creep of 1 mm/s is lateral.
            j.observe(k * MS, Vector3::new(1.0 - 0.001 * t, 2.0 + fwd, 0.28), &rot, &feet(), 0b1111);
        }
    }

    #[test]
    fn forward_speed_is_along_the_initial_heading_over_the_last_half() {
        let mut j = Judge::new();
        walk(&mut j);
        let v = j.verdict();
        // The last half is [5, 10) s: 0.3 m/s; the whole run would give 0.24 m/s.
        assert!((v.steady_from_s - 5.0).abs() < 0.01, "{}", v.steady_from_s);
        assert!((v.mean_forward_speed_mps - 0.3).abs() < 1e-6, "{}", v.mean_forward_speed_mps);
        // Bounded memory: 10 000 ticks in at most TRACK_SAMPLES samples.
        assert!(j.track.len() <= TRACK_SAMPLES && j.stride > 1);
    }

    #[test]
    fn an_explicit_steady_start_is_honoured() {
        let mut j = Judge::with_steady_from_s(1.0);
        walk(&mut j);
        let v = j.verdict();
        // From 1 s: 2.4 m in 9 s (one of them standing).
        assert!((v.steady_from_s - 1.0).abs() < 1e-9);
        assert!((v.mean_forward_speed_mps - 2.4 / 8.999).abs() < 1e-3, "{}", v.mean_forward_speed_mps);
        // Nothing observed yet: no speed, no NaN.
        assert_eq!(Judge::new().verdict().mean_forward_speed_mps, 0.0);
    }

    #[test]
    fn lateral_drift_is_where_the_base_ends_sideways() {
        let mut j = Judge::new();
        walk(&mut j);
        let v = j.verdict();
        // 1 mm/s sideways for 9.999 s, perpendicular to the heading (world −x here).
        assert!((v.lateral_drift_m - 0.009999).abs() < 1e-9, "{}", v.lateral_drift_m);
        // Out 10 cm and back to 2 cm: the drift is 2 cm, the deviation 10 cm.
        let mut j = Judge::new();
        for (k, y) in [0.0, 0.1, 0.02].iter().enumerate() {
            j.observe(k as u64 * MS, Vector3::new(0.3, *y, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        }
        let v = j.verdict();
        assert!((v.lateral_drift_m - 0.02).abs() < 1e-12 && (v.max_lateral_dev_m - 0.1).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn contact_changes_count_from_the_first_push_only() {
        let masks = [0b1111u8, 0b1001, 0b1111, 0b0110, 0b1111, 0b1111];
        let run = |events: &[(usize, FiredEvent)]| {
            let mut j = Judge::new();
            for (k, m) in masks.iter().enumerate() {
                for (_, e) in events.iter().filter(|(at, _)| *at == k) {
                    j.event(e);
                }
                j.observe(k as u64 * MS, Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), *m);
            }
            j.verdict().contact_changes_after_push
        };
        let push = FiredEvent::Push { delta_v: [0.0, 0.5, 0.0] };
        assert_eq!(run(&[]), 0, "no push: no count, however the feet step");
        assert_eq!(run(&[(0, FiredEvent::MotorBlock { duration_s: 0.1 })]), 0, "only a push starts the count");
        // From tick 2 on: 1001→1111 (FL, RR touch down), 1111→0110 (FR, RL lift off),
        // 0110→1111 (FR, RL touch down).
        assert_eq!(run(&[(2, push)]), 6);
        // A second push does not restart or double the count.
        assert_eq!(run(&[(2, push), (4, push)]), 6);
        assert_eq!(run(&[(0, push)]), 2 + 6);
    }
}
