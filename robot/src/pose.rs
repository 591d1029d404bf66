//! Reference poses.

use crate::motors::NUM_MOTORS;

/// Per-leg stand pose [hip, thigh, calf], rad: the "home" pose of MuJoCo Menagerie and
/// motion_imitation (a1.md C.1); the trunk settles near z ≈ 0.28 m on flat ground.
pub const STAND_LEG_POSE: [f64; 3] = [0.0, 0.9, -1.8];

/// The stand pose for all 12 motors in SDK order.
pub const STAND_POSE: [f64; NUM_MOTORS] = {
    let mut q = [0.0; NUM_MOTORS];
    let mut i = 0;
    while i < NUM_MOTORS {
        q[i] = STAND_LEG_POSE[i % 3];
        i += 1;
    }
    q
};

/// Joint PD gains (kp N·m/rad, kd N·m·s/rad) per [hip, thigh, calf] that Unitree's guide uses on the
/// real robot in stance (a1.md C.1); a safe default for a position-hold stand.
pub const STANCE_KP: [f64; 3] = [60.0, 40.0, 80.0];
/// See [`STANCE_KP`].
pub const STANCE_KD: [f64; 3] = [5.0, 4.0, 7.0];
