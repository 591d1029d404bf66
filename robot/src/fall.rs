//! When the robot has fallen: the one rule every referee, scenario and test of the stack uses.
//!
//! **fell** = trunk height < [`FALL_HEIGHT_M`] above the ground, or |roll| or |pitch| >
//! [`FALL_TILT_RAD`], or any trunk-ground contact (a corner of the trunk's collision box,
//! [`TRUNK_BOX`], below the ground).

use crate::attitude::roll_pitch_yaw;

/// Trunk collision box (length x, width y, height z), m, centred on the base frame (unitree_ros
/// `a1_description/xacro/const.xacro`).
pub const TRUNK_BOX: [f64; 3] = [0.267, 0.194, 0.114];
/// Base height above the ground below which the robot has fallen, m.
pub const FALL_HEIGHT_M: f64 = 0.15;
/// |roll| or |pitch| beyond which the robot has fallen, rad.
pub const FALL_TILT_RAD: f64 = 0.8;

/// Which parts of the rule hold for one pose (each on its own, for tests and reports).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FallCheck {
    /// Base height above the ground, m.
    pub height_m: f64,
    /// max(|roll|, |pitch|), rad.
    pub tilt_rad: f64,
    /// Height of the lowest trunk-box corner above the ground, m.
    pub lowest_corner_m: f64,
}

impl FallCheck {
    /// The base at `p` (world, m) with orientation `q` = (x, y, z, w), over flat ground at
    /// height `ground_z`.
    pub fn of(p: &[f64; 3], q: &[f64; 4], ground_z: f64) -> Self {
        let (roll, pitch, _) = roll_pitch_yaw(q);
        // z of R·c for a corner c = (±a, ±b, ±c): the third row of R dotted with c; the lowest
        // corner takes each term's negative magnitude.
        let [x, y, z, w] = *q;
        let r20 = 2.0 * (x * z - w * y);
        let r21 = 2.0 * (y * z + w * x);
        let r22 = 1.0 - 2.0 * (x * x + y * y);
        let h = [TRUNK_BOX[0] / 2.0, TRUNK_BOX[1] / 2.0, TRUNK_BOX[2] / 2.0];
        let drop = (r20 * h[0]).abs() + (r21 * h[1]).abs() + (r22 * h[2]).abs();
        Self { height_m: p[2] - ground_z, tilt_rad: roll.abs().max(pitch.abs()), lowest_corner_m: p[2] - drop - ground_z }
    }

    /// Whether this pose counts as fallen (module rule).
    pub fn fell(&self) -> bool {
        // Written so that NaN counts as fallen.
        !(self.height_m >= FALL_HEIGHT_M && self.tilt_rad <= FALL_TILT_RAD && self.lowest_corner_m >= 0.0)
    }
}

/// Whether the base at `p` with orientation `q` = (x, y, z, w) over ground at `ground_z` has fallen.
pub fn fell(p: &[f64; 3], q: &[f64; 4], ground_z: f64) -> bool {
    FallCheck::of(p, q, ground_z).fell()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roll(a: f64) -> [f64; 4] {
        [(a / 2.0).sin(), 0.0, 0.0, (a / 2.0).cos()]
    }

    /// (x, y, z, w) of Ry(p)·Rx(r).
    fn roll_pitch(r: f64, p: f64) -> [f64; 4] {
        let (cr, sr, cp, sp) = ((r / 2.0).cos(), (r / 2.0).sin(), (p / 2.0).cos(), (p / 2.0).sin());
        [sr * cp, cr * sp, -sr * sp, cr * cp]
    }

    #[test]
    fn each_part_of_the_rule_alone_makes_a_fall() {
        let up = [0.0, 0.0, 0.0, 1.0];
        assert!(!fell(&[0.0, 0.0, 0.28], &up, 0.0), "standing");
        // Height alone.
        let c = FallCheck::of(&[0.0, 0.0, 0.14], &up, 0.0);
        assert!(c.fell() && c.tilt_rad == 0.0 && c.lowest_corner_m > 0.0);
        // Tilt alone: 0.85 rad of roll high above the ground.
        let c = FallCheck::of(&[0.0, 0.0, 1.0], &roll(0.85), 0.0);
        assert!(c.fell() && c.height_m > FALL_HEIGHT_M && c.lowest_corner_m > 0.0);
        // Corner alone: rolled and pitched 0.78 rad (within the tilt limit) at 0.16 m (above the
        // height limit), a corner of the box is 1 cm below the ground.
        let c = FallCheck::of(&[0.0, 0.0, 0.16], &roll_pitch(0.78, 0.78), 0.0);
        assert!(c.height_m >= FALL_HEIGHT_M && c.tilt_rad <= FALL_TILT_RAD, "{c:?}");
        assert!(c.lowest_corner_m < 0.0 && c.fell(), "{c:?}");
        // The ground height counts.
        assert!(fell(&[0.0, 0.0, 0.28], &up, 0.2));
        assert!(fell(&[0.0, 0.0, f64::NAN], &up, 0.0));
    }

    #[test]
    fn the_lowest_corner_is_that_of_the_rotated_box() {
        // Level: half the box height below the base.
        let c = FallCheck::of(&[0.0, 0.0, 0.3], &[0.0, 0.0, 0.0, 1.0], 0.0);
        assert!((c.lowest_corner_m - (0.3 - 0.057)).abs() < 1e-12);
        // Rolled 0.5 rad: the lowest of the 8 corners computed one by one.
        let a: f64 = 0.5;
        let lowest = [-1.0, 1.0].iter().flat_map(|&sy| [-1.0, 1.0].map(|sz| 0.3 + a.sin() * sy * 0.097 + a.cos() * sz * 0.057)).fold(f64::INFINITY, f64::min);
        let c = FallCheck::of(&[0.0, 0.0, 0.3], &roll(a), 0.0);
        assert!((c.lowest_corner_m - lowest).abs() < 1e-12, "{} vs {lowest}", c.lowest_corner_m);
    }
}
