//! The scenario's referee: fall, deviation, foot slip and end-to-end latency, judged on the true
//! state, with the definitions every test and summary of the stack uses.
//!
//! - **fell**: trunk height < 0.15 m, or |roll| or |pitch| > 0.8 rad, or any trunk-ground contact
//!   (a corner of the trunk's collision box, 0.267 × 0.194 × 0.114 m, below the ground);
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

/// Trunk collision box half-extents (ROS `const.xacro`), m.
const TRUNK_HALF: [f64; 3] = [0.267 / 2.0, 0.194 / 2.0, 0.114 / 2.0];
/// Height below which the trunk counts as fallen, m.
pub const FALL_HEIGHT_M: f64 = 0.15;
/// Roll or pitch beyond which the robot counts as fallen, rad.
pub const FALL_TILT_RAD: f64 = 0.8;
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
        let (roll, pitch, yaw) = rot.euler_angles();
        let (p0, yaw0) = *self.start.get_or_insert((p, yaw));
        let d = p - p0;
        let lateral = -yaw0.sin() * d.x + yaw0.cos() * d.y;
        let v = &mut self.verdict;
        v.max_lateral_dev_m = v.max_lateral_dev_m.max(lateral.abs());
        v.final_offset_m = (d.x * d.x + d.y * d.y).sqrt();
        v.min_trunk_height_m = v.min_trunk_height_m.min(p.z);
        v.max_tilt_rad = v.max_tilt_rad.max(roll.abs()).max(pitch.abs());
        let mut lowest_corner = f64::INFINITY;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let c = p + rot * Vector3::new(sx * TRUNK_HALF[0], sy * TRUNK_HALF[1], sz * TRUNK_HALF[2]);
                    lowest_corner = lowest_corner.min(c.z);
                }
            }
        }
        if p.z < FALL_HEIGHT_M || roll.abs() > FALL_TILT_RAD || pitch.abs() > FALL_TILT_RAD || lowest_corner < 0.0 {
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
            l.sort_by(|a, b| a.total_cmp(b));
            let at = |q: f64| l[((l.len() - 1) as f64 * q).round() as usize];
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
        // Rolled 0.5 rad at 0.2 m: not beyond the tilt limit, but a trunk corner touches the ground.
        j.observe(Vector3::new(0.0, 0.05, 0.09), &UnitQuaternion::from_euler_angles(0.5, 0.0, 0.0), &f, 0b1111);
        assert!(j.verdict().fell);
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
