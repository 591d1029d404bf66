//! Joint, torque and velocity limits, armature and foot geometry.
//!
//! Limits are the URDF's (a1.md B.4, B.5): the SDK's rounded `a1_const.h` bounds lie within
//! 0.003 rad of them.

use crate::motors::{motor_leg_joint, JointKind, NUM_MOTORS};

/// Hip (abduction) joint range, rad (URDF ±46°).
pub const HIP_RANGE: (f64, f64) = (-0.802851455917, 0.802851455917);
/// Thigh joint range, rad (URDF −60°..240°). The URDF's decimal literals are kept verbatim (a test
/// in `dynamics` compares the URDF against these), hence not `FRAC_PI_3`.
#[allow(clippy::approx_constant)]
pub const THIGH_RANGE: (f64, f64) = (-1.0471975512, 4.18879020479);
/// Calf (knee) joint range, rad (URDF −154.5°..−52.5°).
pub const CALF_RANGE: (f64, f64) = (-2.69653369433, -0.916297857297);

/// Peak joint torque of every A1 joint, N·m (URDF `*_torque_max`, a1.md B.5).
pub const TORQUE_LIMIT: f64 = 33.5;
/// Peak joint speed of every A1 joint, rad/s (URDF `*_velocity_max`, a1.md B.5).
pub const VELOCITY_LIMIT: f64 = 21.0;
/// Gear ratio of the A1 joint motor (a1.md B.5, actuator SDK).
pub const GEAR_RATIO: f64 = 9.1;

/// Reflected rotor inertia added to each joint's diagonal of the mass matrix, kg·m².
///
/// Unitree publishes no rotor inertia for the A1. We use 0.01 kg·m² (MuJoCo Menagerie's modelling
/// choice, a1.md B.3), which corresponds to a rotor inertia of about 1.2e−4 kg·m² through the 9.1:1
/// gearbox — the order of magnitude of Unitree's other motors. The value matters for the simulator's
/// stability at stiff gains and for the planner's model; change it here only.
pub const ARMATURE: f64 = 0.01;

/// Foot collision sphere radius, m (URDF `foot_radius`). Foot heights are measured at the contact
/// point: the sphere centre's height minus this radius.
pub const FOOT_RADIUS: f64 = 0.02;

/// Position range (lower, upper) of a joint kind, rad.
pub const fn joint_range(kind: JointKind) -> (f64, f64) {
    match kind {
        JointKind::Hip => HIP_RANGE,
        JointKind::Thigh => THIGH_RANGE,
        JointKind::Calf => CALF_RANGE,
    }
}

/// Lower position limits in SDK motor order, rad.
pub const JOINT_LOWER: [f64; NUM_MOTORS] = per_motor_range(0);
/// Upper position limits in SDK motor order, rad.
pub const JOINT_UPPER: [f64; NUM_MOTORS] = per_motor_range(1);

const fn per_motor_range(which: usize) -> [f64; NUM_MOTORS] {
    let mut out = [0.0; NUM_MOTORS];
    let mut i = 0;
    while i < NUM_MOTORS {
        let (_, kind) = motor_leg_joint(i);
        let r = joint_range(kind);
        out[i] = if which == 0 { r.0 } else { r.1 };
        i += 1;
    }
    out
}

/// Clamp `q` to the position range of SDK motor `i`.
pub fn clamp_joint_position(i: usize, q: f64) -> f64 {
    q.clamp(JOINT_LOWER[i], JOINT_UPPER[i])
}

/// Clamp a torque to ±[`TORQUE_LIMIT`].
pub fn clamp_torque(tau: f64) -> f64 {
    tau.clamp(-TORQUE_LIMIT, TORQUE_LIMIT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_motor_limits_repeat_hip_thigh_calf_for_every_leg() {
        for leg in 0..4 {
            assert_eq!((JOINT_LOWER[3 * leg], JOINT_UPPER[3 * leg]), HIP_RANGE);
            assert_eq!((JOINT_LOWER[3 * leg + 1], JOINT_UPPER[3 * leg + 1]), THIGH_RANGE);
            assert_eq!((JOINT_LOWER[3 * leg + 2], JOINT_UPPER[3 * leg + 2]), CALF_RANGE);
        }
    }

    #[test]
    fn urdf_limits_agree_with_sdk_constants_within_rounding() {
        // a1_const.h: hip ±0.802, thigh −1.05..4.19, calf −2.7..−0.916.
        let sdk = [(-0.802, 0.802), (-1.05, 4.19), (-2.7, -0.916)];
        for (kind, (lo, hi)) in JointKind::ALL.into_iter().zip(sdk) {
            let (l, h) = joint_range(kind);
            assert!((l - lo).abs() < 4e-3 && (h - hi).abs() < 4e-3, "{kind:?}");
        }
    }

    #[test]
    fn clamps_saturate_at_the_limits() {
        assert_eq!(clamp_torque(100.0), TORQUE_LIMIT);
        assert_eq!(clamp_torque(-100.0), -TORQUE_LIMIT);
        assert_eq!(clamp_joint_position(2, 0.0), CALF_RANGE.1);
        assert_eq!(clamp_joint_position(0, 0.1), 0.1);
    }
}
