//! Collision points of the A1 besides the feet: what a falling robot lands on.
//!
//! Every shape is reduced to spheres fixed to bodies (a box corner is a sphere of radius 0),
//! because against flat ground that is exact: the lowest point of a box is one of its corners, of
//! a sphere its centre minus the radius, and of the convex hull of two spheres (a capsule,
//! tapered or not) the lowest point of the lower sphere. The points:
//!
//! - **trunk**: the 8 corners of Unitree's trunk collision box [`robot::fall::TRUNK_BOX`]
//!   (0.267 × 0.194 × 0.114 m, centred on the base frame), on the base;
//! - **hips**: a sphere of the hip motor's radius ([`A1_HIP_RADIUS`], Unitree's hip collision
//!   cylinder) at each hip joint, on the base (the hip turns about an axis through that point, so
//!   the point moves with the base only);
//! - **thighs**: the hull of a sphere at the thigh joint ([`A1_THIGH_SHOULDER_RADIUS`], the
//!   thigh-shoulder collision cylinder, on the hip body) and one at the knee
//!   ([`A1_KNEE_RADIUS`], on the thigh body): a tapered capsule around the thigh collision box;
//! - **calves**: the hull of the knee sphere and the foot sphere ([`Model::feet`]), around the
//!   calf collision box (0.016 × 0.016 m, thinner than both spheres).
//!
//! Dimensions are those of unitree_ros `a1_description` (`xacro/const.xacro` 49e936b, the parameter
//! set the shipped URDF is generated from). The shipped URDF carries only the foot spheres — the
//! model needs no other collision geometry, and its text is fingerprinted by the gait reference —
//! so the points are placed here from the model's own joint placements, which also keeps them
//! right on a variant of the model (e.g. randomised masses).

use super::Model;
use crate::error::ModelError;
use crate::scalar::Scalar;
use nalgebra::Vector3;
use robot::{FOOT_NAMES, MOTOR_NAMES, NUM_LEGS};

/// Hip collision radius, m (unitree_ros `hip_radius`: the hip motor's cylinder).
pub const A1_HIP_RADIUS: f64 = 0.046;
/// Thigh-shoulder collision radius, m (unitree_ros `thigh_shoulder_radius`: the thigh motor's
/// cylinder around the thigh joint).
pub const A1_THIGH_SHOULDER_RADIUS: f64 = 0.041;
/// Knee collision radius, m: half the thigh collision box's depth (unitree_ros `thigh_height`
/// 0.034), so the knee sphere is flush with the thigh box where it ends at the knee and covers
/// the calf box's top (0.016 m square).
pub const A1_KNEE_RADIUS: f64 = 0.017;

/// Which part of the robot a collision point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionKind {
    /// A corner of the trunk box.
    TrunkCorner,
    /// The hip motor at a hip joint.
    Hip,
    /// The thigh motor at a thigh joint (top of the thigh capsule).
    ThighShoulder,
    /// The knee (calf joint): bottom of the thigh capsule, top of the calf.
    Knee,
}

/// A collision sphere fixed to a body, touching flat ground at its lowest point.
#[derive(Clone, Debug)]
pub struct CollisionPoint<T: Scalar> {
    /// Name, e.g. `trunk_corner_+x-y+z` or `FR_knee`.
    pub name: String,
    /// Part of the robot.
    pub kind: CollisionKind,
    /// SDK leg of a leg point (`None` for the trunk corners).
    pub leg: Option<usize>,
    /// Body the sphere is fixed to.
    pub body: usize,
    /// Sphere centre in the body's joint frame, m.
    pub position: Vector3<T>,
    /// Sphere radius, m (0 for a box corner).
    pub radius: T,
    /// Velocity indices that move the point ([`Model::support`] of its body), ascending.
    pub support: Vec<usize>,
}

/// Number of points [`Model::a1_collision_points`] returns: 8 trunk corners and 3 per leg.
pub const A1_COLLISION_POINTS: usize = 8 + 3 * NUM_LEGS;

impl Model<f64> {
    /// The A1's collision points besides the feet (see the module docs), in this order: the 8
    /// trunk corners (corner `c` has the sign of bit 2, 1, 0 of `c` in x, y, z: `c = 0` is
    /// (−, −, −), `c = 7` is (+, +, +)), then per kind the 4 legs in SDK order: hips, thigh
    /// shoulders, knees ([`A1_COLLISION_POINTS`] in all). Works for any model with the SDK joint
    /// names; an error names a missing joint.
    pub fn a1_collision_points(&self) -> Result<Vec<CollisionPoint<f64>>, ModelError> {
        let mut points = Vec::with_capacity(A1_COLLISION_POINTS);
        let half = robot::fall::TRUNK_BOX.map(|d| d / 2.0);
        for c in 0..8 {
            let sign = |bit: usize| if c >> bit & 1 == 1 { 1.0 } else { -1.0 };
            let (sx, sy, sz) = (sign(2), sign(1), sign(0));
            let axis = |s: f64, name: char| format!("{}{name}", if s > 0.0 { '+' } else { '-' });
            points.push(CollisionPoint {
                name: format!(
                    "trunk_corner_{}{}{}",
                    axis(sx, 'x'),
                    axis(sy, 'y'),
                    axis(sz, 'z')
                ),
                kind: CollisionKind::TrunkCorner,
                leg: None,
                body: 0,
                position: Vector3::new(sx * half[0], sy * half[1], sz * half[2]),
                radius: 0.0,
                support: self.support(0),
            });
        }
        let joint = |leg: usize, j: usize| {
            self.body_of_joint(MOTOR_NAMES[3 * leg + j])
                .ok_or_else(|| ModelError::MissingJoint(MOTOR_NAMES[3 * leg + j].into()))
        };
        // Each point sits at a joint's origin, which that joint's own rotation does not move: it
        // is fixed to the joint's parent body, at the joint placement's translation.
        let kinds = [
            (CollisionKind::Hip, 0, "hip", A1_HIP_RADIUS),
            (
                CollisionKind::ThighShoulder,
                1,
                "thigh_shoulder",
                A1_THIGH_SHOULDER_RADIUS,
            ),
            (CollisionKind::Knee, 2, "knee", A1_KNEE_RADIUS),
        ];
        for (kind, j, suffix, radius) in kinds {
            for (leg, foot) in FOOT_NAMES.iter().enumerate() {
                let child = joint(leg, j)?;
                let body = self.parent[child];
                let prefix = foot.trim_end_matches("_foot");
                points.push(CollisionPoint {
                    name: format!("{prefix}_{suffix}"),
                    kind,
                    leg: Some(leg),
                    body,
                    position: self.joint_placement[child].translation,
                    radius,
                    support: self.support(body),
                });
            }
        }
        Ok(points)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_a1_points_sit_at_the_joints_and_the_trunk_box_corners() {
        let model = Model::a1().unwrap();
        let points = model.a1_collision_points().unwrap();
        assert_eq!(points.len(), A1_COLLISION_POINTS);
        for (c, p) in points[..8].iter().enumerate() {
            assert_eq!(
                (p.kind, p.body, p.radius, p.support.len()),
                (CollisionKind::TrunkCorner, 0, 0.0, 6)
            );
            assert!(
                (p.position.abs() - Vector3::new(0.1335, 0.097, 0.057)).norm() < 1e-12,
                "{}",
                p.name
            );
            assert_eq!(p.position.x > 0.0, c & 4 != 0, "{}", p.name);
        }
        assert_eq!(points[7].name, "trunk_corner_+x+y+z");
        for leg in 0..NUM_LEGS {
            let (hip, shoulder, knee) = (&points[8 + leg], &points[12 + leg], &points[16 + leg]);
            assert_eq!(hip.name, format!("{}_hip", &FOOT_NAMES[leg][..2]));
            // Hip joint on the trunk at (±0.1805, ±0.047, 0); thigh joint 0.0838 m outboard on the
            // hip; knee 0.2 m down the thigh (the unitree_ros kinematic values).
            assert_eq!((hip.body, hip.support.len()), (0, 6));
            assert!((hip.position.abs() - Vector3::new(0.1805, 0.047, 0.0)).norm() < 1e-12);
            assert_eq!(shoulder.support.len(), 7);
            assert!((shoulder.position.abs() - Vector3::new(0.0, 0.0838, 0.0)).norm() < 1e-12);
            assert_eq!(knee.support.len(), 8);
            assert!((knee.position - Vector3::new(0.0, 0.0, -0.2)).norm() < 1e-12);
            // The knee is on the foot's chain, one joint above it.
            let foot = &model.feet[leg];
            assert_eq!(model.parent[foot.body], knee.body);
            assert_eq!(&foot.support[..8], &knee.support[..]);
        }
    }
}
