//! The robot's collision points besides the feet — trunk box corners, hips, thigh shoulders and
//! knees ([`dynamics::Model::a1_collision_points`]) — held in fixed-size arrays for the step.
//!
//! They obey the feet's contact model exactly (same gap rule, friction, solve). What is theirs
//! is a cheap test that keeps a robot on its feet from paying for them: a point joins the
//! contact problem only when its predicted gap `gap + dt·min(u_z, 0)` is below the margin, and
//! `u_z` needs the point's Jacobian; [`BodyPoints::far_from_ground`] first bounds |u_z| by a
//! speed bound that needs none (lever arms fixed by the link lengths), and
//! [`BodyPoints::all_far_from_ground`] does so for the whole body at once. A point that cannot
//! reach the margin this step is skipped after a few flops, and the decision is the same as
//! with the exact `u_z`.

use dynamics::{CollisionKind, Data, Model};
use nalgebra::{DVector, Vector3};
use robot::NV;

/// Collision points besides the feet (8 trunk corners, then hips, thigh shoulders, knees, 4 each
/// in SDK leg order; the order of [`dynamics::Model::a1_collision_points`]).
pub const NUM_BODY_POINTS: usize = dynamics::model::A1_COLLISION_POINTS;

/// Index range of each kind of point in the body-point arrays.
pub mod index {
    use std::ops::Range;
    /// The 8 trunk box corners.
    pub const TRUNK_CORNERS: Range<usize> = 0..8;
    /// Hip spheres, SDK leg order.
    pub const HIPS: Range<usize> = 8..12;
    /// Thigh-shoulder spheres (tops of the thigh capsules), SDK leg order.
    pub const THIGH_SHOULDERS: Range<usize> = 12..16;
    /// Knee spheres, SDK leg order.
    pub const KNEES: Range<usize> = 16..20;
}

/// Mask (bit i = body point i) of one index range.
pub const fn mask_of(range: std::ops::Range<usize>) -> u32 {
    ((1u32 << (range.end - range.start)) - 1) << range.start
}

/// The body points of a model, with the lever arms that bound their speed.
#[derive(Debug, Clone)]
pub struct BodyPoints {
    body: [usize; NUM_BODY_POINTS],
    local: [Vector3<f64>; NUM_BODY_POINTS],
    radius: [f64; NUM_BODY_POINTS],
    /// Support of each point's body (ascending velocity indices) and its length.
    support: [[usize; NV]; NUM_BODY_POINTS],
    support_len: [usize; NUM_BODY_POINTS],
    kind: [CollisionKind; NUM_BODY_POINTS],
    /// Bound on |p − o| for the base origin (entries 0..6) and each joint origin on the point's
    /// chain (its velocity index), m: the sum of the link offsets between them, which no joint
    /// angle can exceed. Zero off the support.
    lever: [[f64; NV]; NUM_BODY_POINTS],
    /// The largest lever of any point about the base, and about any joint.
    max_base_lever: f64,
    max_joint_lever: f64,
    /// Lowest gap of the last [`Self::place`], m.
    lowest_gap: f64,
}

impl BodyPoints {
    /// The A1's body points on `model` (any model with the SDK joint names).
    pub fn new(model: &Model) -> Result<Self, String> {
        let points = model.a1_collision_points().map_err(|e| e.to_string())?;
        if points.len() != NUM_BODY_POINTS {
            return Err(format!("{} collision points, expected {NUM_BODY_POINTS}", points.len()));
        }
        let ranges = [
            (index::TRUNK_CORNERS, CollisionKind::TrunkCorner),
            (index::HIPS, CollisionKind::Hip),
            (index::THIGH_SHOULDERS, CollisionKind::ThighShoulder),
            (index::KNEES, CollisionKind::Knee),
        ];
        for (range, kind) in ranges {
            if let Some(p) = points[range].iter().find(|p| p.kind != kind) {
                return Err(format!("collision point `{}` is out of the {kind:?} range of `index`", p.name));
            }
        }
        let mut support = [[0; NV]; NUM_BODY_POINTS];
        let mut lever = [[0.0; NV]; NUM_BODY_POINTS];
        for i in 0..NUM_BODY_POINTS {
            let p = &points[i];
            support[i][..p.support.len()].copy_from_slice(&p.support);
            // Walk from the point's body to the root, adding each joint's offset from its parent.
            let mut reach = p.position.norm();
            let mut k = p.body;
            while k != 0 {
                lever[i][Model::<f64>::v_index(k)] = reach;
                reach += model.joint_placement[k].translation.norm();
                k = model.parent[k];
            }
            lever[i][..6].fill(reach);
        }
        let max_of = |range: std::ops::Range<usize>| lever.iter().flat_map(|l| l[range.clone()].iter().copied()).fold(0.0, f64::max);
        Ok(Self {
            body: std::array::from_fn(|i| points[i].body),
            local: std::array::from_fn(|i| points[i].position),
            radius: std::array::from_fn(|i| points[i].radius),
            support,
            support_len: std::array::from_fn(|i| points[i].support.len()),
            kind: std::array::from_fn(|i| points[i].kind),
            max_base_lever: max_of(0..6),
            max_joint_lever: max_of(6..NV),
            lever,
            lowest_gap: f64::INFINITY,
        })
    }

    /// Writes each sphere's gap to the ground (lowest point − ground) into `gap`, from the world
    /// placements in `data` (after any kinematics pass at the step's q). Only heights: the full
    /// position is made for a point that may touch ([`Self::position`]).
    pub fn place(&mut self, data: &Data, ground_height: f64, gap: &mut [f64; NUM_BODY_POINTS]) {
        let mut lowest = f64::INFINITY;
        for (i, g) in gap.iter_mut().enumerate() {
            let m = &data.kinematics.world[self.body[i]];
            let z = m.rotation.row(2).transpose().dot(&self.local[i]) + m.translation.z;
            *g = z - self.radius[i] - ground_height;
            lowest = lowest.min(*g);
        }
        self.lowest_gap = lowest;
    }

    /// Sphere centre of point `i`, world frame, m, from the placements in `data`.
    pub fn position(&self, i: usize, data: &Data) -> Vector3<f64> {
        data.kinematics.world[self.body[i]].act_point(&self.local[i])
    }

    /// Body point `i` is fixed to.
    pub fn body(&self, i: usize) -> usize {
        self.body[i]
    }

    /// Support of point `i` (ascending velocity indices).
    pub fn support(&self, i: usize) -> &[usize] {
        &self.support[i][..self.support_len[i]]
    }

    /// Part of the robot point `i` belongs to.
    pub fn kind(&self, i: usize) -> CollisionKind {
        self.kind[i]
    }

    /// Whether every point stays at or above `margin` through a step of `dt` at velocity `v`
    /// (the gaps of the last [`Self::place`]): one bound for the whole body, what a robot on its
    /// feet pays per pass.
    pub fn all_far_from_ground(&self, margin: f64, dt: f64, v: &DVector<f64>) -> bool {
        let reach = self.lowest_gap - margin;
        if reach <= 0.0 {
            return false;
        }
        let (linear, angular) = base_speeds(v);
        let joints: f64 = v.as_slice()[6..].iter().map(|x| x.abs()).sum();
        dt * (linear + angular * self.max_base_lever + joints * self.max_joint_lever) < reach
    }

    /// Whether point `i`, with gap `gap`, stays at or above `margin` through a step of `dt` at
    /// velocity `v` whatever its direction: the triangle inequality on ṗ = R (v_lin + ω × r) +
    /// Σ q̇_j a_j × (p − o_j) bounds |u_z| by |v_lin| + |ω| |p − p_base| + Σ |q̇_j| |p − o_j|
    /// (unit joint axes a_j, joint origins o_j), and each distance by the point's lever. True
    /// means the exact gap rule would skip it too.
    pub fn far_from_ground(&self, i: usize, gap: f64, margin: f64, dt: f64, v: &DVector<f64>) -> bool {
        let reach = gap - margin;
        if reach <= 0.0 {
            return false;
        }
        let (linear, angular) = base_speeds(v);
        let lever = &self.lever[i];
        let mut speed = linear + angular * lever[0];
        for &j in &self.support(i)[6..] {
            speed += v[j].abs() * lever[j];
        }
        dt * speed < reach
    }
}

/// |v_lin| and |ω| of the base part of `v` (the base frame's rotation keeps norms).
fn base_speeds(v: &DVector<f64>) -> (f64, f64) {
    ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(), (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The levers bound the distances at any joint angles, which is what makes the speed test
    /// conservative (a point it skips could not have reached the margin).
    #[test]
    fn levers_bound_the_distances_from_every_joint_at_any_angles() {
        let model = Model::a1().unwrap();
        let mut data = Data::new(&model);
        let body = BodyPoints::new(&model).unwrap();
        let mut q = dynamics::neutral(&model);
        for trial in 0..50 {
            for j in 7..model.nq {
                q[j] = 3.0 * ((trial * 31 + j * 7) as f64 * 0.37).sin();
            }
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            for i in 0..NUM_BODY_POINTS {
                let p = body.position(i, &data);
                let base = (p - data.kinematics.world[0].translation).norm();
                assert!(base <= body.lever[i][0] + 1e-12 && body.lever[i][0] <= body.max_base_lever);
                for &j in &body.support(i)[6..] {
                    let d = (p - data.kinematics.world[j - 5].translation).norm();
                    assert!(d <= body.lever[i][j] + 1e-12, "point {i} joint {j}: {d} > {}", body.lever[i][j]);
                    assert!(body.lever[i][j] <= body.max_joint_lever);
                }
            }
        }
        assert!(body.max_joint_lever > 0.2 && body.max_base_lever > 0.3, "{} {}", body.max_joint_lever, body.max_base_lever);
    }

    #[test]
    fn masks_of_the_index_ranges() {
        assert_eq!(mask_of(index::TRUNK_CORNERS), 0xff);
        assert_eq!(mask_of(index::KNEES), 0xf << 16);
        assert_eq!(mask_of(index::HIPS) | mask_of(index::THIGH_SHOULDERS), 0xff << 8);
    }
}
