//! The stack's conventions, each pinned by a test. The crate docs state them in prose.

use glam::{DQuat, DVec3};

/// Quaternion from the (x, y, z, w) component order used on every topic.
pub fn quat_from_xyzw(q: &[f64; 4]) -> DQuat {
    DQuat::from_xyzw(q[0], q[1], q[2], q[3])
}

/// (x, y, z, w) components of a quaternion.
pub fn quat_to_xyzw(q: DQuat) -> [f64; 4] {
    [q.x, q.y, q.z, q.w]
}

/// Reorder an SDK IMU quaternion (w, x, y, z) into the topics' (x, y, z, w).
pub fn sdk_wxyz_to_xyzw(q: [f64; 4]) -> [f64; 4] {
    [q[1], q[2], q[3], q[0]]
}

/// Reorder a topic quaternion (x, y, z, w) into the SDK's (w, x, y, z).
pub fn xyzw_to_sdk_wxyz(q: [f64; 4]) -> [f64; 4] {
    [q[3], q[0], q[1], q[2]]
}

/// Gravity in the world frame, m/s² (z up): the `robot` crate's one definition.
pub const GRAVITY_WORLD: [f64; 3] = robot::GRAVITY_WORLD;

/// The specific force an ideal accelerometer at rest reads in a frame with orientation `q_world`:
/// f = Rᵀ(a − g) with a = 0, i.e. +9.81 along the world's up axis expressed in the sensor frame.
pub fn specific_force_at_rest(q_world: DQuat) -> DVec3 {
    q_world.inverse() * -DVec3::from_array(GRAVITY_WORLD)
}

/// Indices into the solver's state layout x = [q (19), v (18)] and its 36-column tangent chart.
pub mod layout {
    /// q: base position p (world), 3 entries.
    pub const Q_BASE_POSITION: core::ops::Range<usize> = 0..3;
    /// q: base quaternion (x, y, z, w), 4 entries.
    pub const Q_BASE_QUATERNION: core::ops::Range<usize> = 3..7;
    /// q: joint positions in SDK order, 12 entries.
    pub const Q_JOINTS: core::ops::Range<usize> = 7..19;
    /// v: base linear velocity, base frame.
    pub const V_BASE_LINEAR: core::ops::Range<usize> = 0..3;
    /// v: base angular velocity, base frame.
    pub const V_BASE_ANGULAR: core::ops::Range<usize> = 3..6;
    /// v: joint rates, SDK order.
    pub const V_JOINTS: core::ops::Range<usize> = 6..18;
    /// Tangent chart of x ⊖ x_ref (K's 36 columns): first the configuration part (18, in the
    /// layout of v: base translation, base rotation, joints), then the velocity part (18).
    pub const DX_CONFIGURATION: core::ops::Range<usize> = 0..18;
    /// See [`DX_CONFIGURATION`].
    pub const DX_VELOCITY: core::ops::Range<usize> = 18..36;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topics::{EstimatedState, Knot};
    use robot::{motor_index, JointKind, Leg, NDX, NQ, NUM_MOTORS, NV};

    #[test]
    fn motor_order_on_topics_is_the_sdk_order() {
        // Index 4 of every per-motor array is FL thigh: SDK order, not Pinocchio's alphabetical.
        assert_eq!(motor_index(Leg::FrontLeft, JointKind::Thigh), 4);
        assert_eq!(robot::MOTOR_NAMES[4], "FL_thigh_joint");
        let mut s = EstimatedState::default();
        s.joint_q[4] = 0.7;
        let (q, _) = s.to_qv();
        assert_eq!(q[layout::Q_JOINTS.start + 4], 0.7);
    }

    #[test]
    fn quaternions_on_topics_are_xyzw_and_the_sdk_is_wxyz() {
        let half = std::f64::consts::FRAC_PI_4;
        let yaw90 = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let xyzw = quat_to_xyzw(yaw90);
        assert!((xyzw[2] - half.sin()).abs() < 1e-12 && (xyzw[3] - half.cos()).abs() < 1e-12);
        let wxyz = xyzw_to_sdk_wxyz(xyzw);
        assert_eq!(wxyz[0], xyzw[3]);
        assert_eq!(sdk_wxyz_to_xyzw(wxyz), xyzw);
    }

    #[test]
    fn accelerometer_reads_plus_g_along_z_at_rest() {
        let f = specific_force_at_rest(DQuat::IDENTITY);
        assert!((f - DVec3::new(0.0, 0.0, 9.81)).length() < 1e-12);
        // Rolled +90° about x, the sensor's +y axis points up: the reading moves to +y.
        let f = specific_force_at_rest(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2));
        assert!((f - DVec3::new(0.0, 9.81, 0.0)).length() < 1e-9, "{f:?}");
    }

    #[test]
    fn estimated_state_linear_velocity_is_world_and_solver_state_is_base_frame() {
        let mut s = EstimatedState::default();
        s.base_orientation_xyzw = quat_to_xyzw(DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2));
        s.base_linear_velocity_world = [1.0, 0.0, 0.0];
        let (q, v) = s.to_qv();
        // Facing +y, moving along world +x means moving to the base's right (−y in base frame).
        assert!((v[0] - 0.0).abs() < 1e-12 && (v[1] + 1.0).abs() < 1e-12);
        let mut back = EstimatedState::default();
        back.set_from_qv(&q, &v);
        for i in 0..3 {
            assert!((back.base_linear_velocity_world[i] - s.base_linear_velocity_world[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn state_layout_and_gain_chart_have_the_documented_sizes() {
        assert_eq!(layout::Q_JOINTS.end, NQ);
        assert_eq!(layout::V_JOINTS.end, NV);
        assert_eq!(layout::DX_VELOCITY.end, NDX);
        assert_eq!(layout::DX_CONFIGURATION.len(), NV);
        // K is row-major: row = motor, column = tangent coordinate.
        let mut kn = Knot::default();
        kn.k[2 * NDX + 20] = 3.0;
        assert_eq!(kn.gain(2, 20), 3.0);
        assert_eq!(kn.k.len(), NUM_MOTORS * NDX);
    }
}
