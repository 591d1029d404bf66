//! The scenario's referee: fall, deviation, foot slip and end-to-end latency, judged on the true
//! state, with the definitions every test and summary of the stack uses.
//!
//! - **fell**: [`robot::fall`] — trunk height < 0.15 m, or |roll| or |pitch| > 0.8 rad, or any
//!   trunk-ground contact (a corner of the trunk's collision box below the ground), at any tick;
//! - **lateral deviation**: base displacement perpendicular to the initial heading;
//! - **foot slip**: horizontal travel of a foot while it is in contact (summed over the run, the
//!   largest foot reported);
//! - **final offset**: horizontal distance of the base from its initial position at the end;
//! - **end-to-end latency**: wall time from publishing a `LowState` to receiving the `LowCmd` that
//!   answers its robot time.

use std::time::Instant;

use nalgebra::{UnitQuaternion, Vector3};
use robot::NUM_LEGS;
use serde::Serialize;

const LATENCY_SLOTS: usize = 256;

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
}

/// Accumulates the verdict tick by tick.
pub struct Judge {
    start: Option<(Vector3<f64>, f64)>,
    verdict: Verdict,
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
            last_feet: [None; NUM_LEGS],
            slip: [0.0; NUM_LEGS],
            published: [(0, None); LATENCY_SLOTS],
            latencies_us: Vec::with_capacity(1 << 16),
        }
    }

    /// Observe the true state after a tick: base position and orientation, foot contact points and
    /// the contact mask.
    pub fn observe(&mut self, p: Vector3<f64>, rot: &UnitQuaternion<f64>, feet: &[Vector3<f64>; NUM_LEGS], mask: u8) {
        let q = [rot.i, rot.j, rot.k, rot.w];
        let yaw = robot::attitude::yaw(&q);
        let (p0, yaw0) = *self.start.get_or_insert((p, yaw));
        let d = p - p0;
        let lateral = -yaw0.sin() * d.x + yaw0.cos() * d.y;
        let v = &mut self.verdict;
        v.max_lateral_dev_m = v.max_lateral_dev_m.max(lateral.abs());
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

    fn slot(t_ns: u64) -> usize {
        ((t_ns / 1_000_000) as usize) % LATENCY_SLOTS
    }

    /// The verdict so far.
    pub fn verdict(&mut self) -> Verdict {
        let mut v = self.verdict;
        if !v.min_trunk_height_m.is_finite() {
            v.min_trunk_height_m = 0.0;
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

    fn feet() -> [Vector3<f64>; 4] {
        [Vector3::new(0.18, -0.13, 0.0), Vector3::new(0.18, 0.13, 0.0), Vector3::new(-0.18, -0.13, 0.0), Vector3::new(-0.18, 0.13, 0.0)]
    }

    #[test]
    fn standing_still_is_no_fall_no_slip_no_deviation() {
        let mut j = Judge::new();
        for _ in 0..10 {
            j.observe(Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        }
        let v = j.verdict();
        assert!(!v.fell && v.max_lateral_dev_m == 0.0 && v.max_foot_slip_m == 0.0);
    }

    #[test]
    fn low_trunk_tilt_and_sliding_feet_are_detected() {
        let mut j = Judge::new();
        j.observe(Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
        let mut f = feet();
        f[0].y += 0.03; // FR slides 3 cm in contact
        f[1].z = 0.05; // FL in the air moves without counting
        j.observe(Vector3::new(0.0, 0.05, 0.28), &UnitQuaternion::identity(), &f, 0b1101);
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
            j.observe(Vector3::new(0.0, 0.0, 0.28), &UnitQuaternion::identity(), &feet(), 0b1111);
            assert!(!j.verdict().fell);
            j.observe(Vector3::new(0.0, 0.0, z), &rot, &feet(), 0b1111);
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
}
