//! Roll, pitch and yaw of a base orientation, defined once: Z-Y-X (yaw about world z, then
//! pitch, then roll), R = Rz(yaw)·Ry(pitch)·Rx(roll), from a unit quaternion in the topics'
//! (x, y, z, w) order. Plain arithmetic, so every crate (with glam, nalgebra or neither) uses
//! the same formulas.
//!
//! ```
//! // 0.3 rad of yaw: (0, 0, sin 0.15, cos 0.15).
//! let q = [0.0, 0.0, 0.15f64.sin(), 0.15f64.cos()];
//! assert!((robot::attitude::yaw(&q) - 0.3).abs() < 1e-12);
//! ```

/// (roll, pitch, yaw), rad, of the unit quaternion `q` = (x, y, z, w); pitch in [−π/2, π/2].
pub fn roll_pitch_yaw(q: &[f64; 4]) -> (f64, f64, f64) {
    let [x, y, z, w] = *q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    (roll, pitch, yaw(q))
}

/// Yaw (heading about world z), rad in (−π, π], of the unit quaternion `q` = (x, y, z, w).
pub fn yaw(q: &[f64; 4]) -> f64 {
    let [x, y, z, w] = *q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (x, y, z, w) of Rz(yaw)·Ry(pitch)·Rx(roll).
    fn from_rpy(r: f64, p: f64, y: f64) -> [f64; 4] {
        let (cr, sr) = ((r / 2.0).cos(), (r / 2.0).sin());
        let (cp, sp) = ((p / 2.0).cos(), (p / 2.0).sin());
        let (cy, sy) = ((y / 2.0).cos(), (y / 2.0).sin());
        [sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy]
    }

    #[test]
    fn round_trips_zyx_angles() {
        for &(r, p, y) in &[(0.0, 0.0, 0.0), (0.5, -0.3, 2.0), (-1.2, 0.7, -3.0), (0.1, 1.4, 0.4)] {
            let (r2, p2, y2) = roll_pitch_yaw(&from_rpy(r, p, y));
            assert!((r - r2).abs() < 1e-12 && (p - p2).abs() < 1e-12 && (y - y2).abs() < 1e-12, "{r} {p} {y} -> {r2} {p2} {y2}");
        }
    }
}
