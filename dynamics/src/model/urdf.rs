//! Building a [`Model`] from URDF text (parsed by urdf-rs).
//!
//! The root link becomes the floating base. Fixed joints are merged into their parent body
//! (inertia and frames), revolute and continuous joints become bodies, in depth-first order with
//! siblings sorted by joint name, which is the order Pinocchio's URDF parser produces.

use super::{Foot, Model};
use crate::error::ModelError;
use crate::spatial::{Inertia, SE3};
use nalgebra::{DVector, Matrix3, Vector3};
use std::collections::HashMap;

/// What the URDF does not say: which links are feet, their radius, rotor armature.
#[derive(Clone, Debug)]
pub struct ModelOptions {
    /// Link names of the feet, in the order the model's foot index uses.
    pub feet: Vec<String>,
    /// Foot sphere radius, m.
    pub foot_radius: f64,
    /// Armature added to every revolute joint's mass-matrix diagonal, kg·m².
    pub armature: f64,
}

/// A link reached in the traversal: the body it belongs to and its pose in that body's frame.
struct LinkFrame {
    body: usize,
    pose: SE3<f64>,
}

fn pose_of(p: &urdf_rs::Pose) -> SE3<f64> {
    let [r, pi, y] = p.rpy.0;
    // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
    let rot = nalgebra::Rotation3::from_euler_angles(r, pi, y).into_inner();
    SE3::new(rot, Vector3::from(p.xyz.0))
}

fn inertia_of(l: &urdf_rs::Link) -> Inertia<f64> {
    let i = &l.inertial.inertia;
    let local = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let frame = pose_of(&l.inertial.origin);
    frame.act_inertia(&Inertia::new(
        l.inertial.mass.value,
        Vector3::zeros(),
        local,
    ))
}

impl Model<f64> {
    /// Parses URDF text into a floating-base model. Any tree of fixed, revolute and continuous
    /// joints loads; the root link is the floating base (or, if the root is a massless link whose
    /// only joint is `floating`, that joint's child). Other joint types are an error.
    pub fn from_urdf_str(urdf: &str, options: &ModelOptions) -> Result<Self, ModelError> {
        let robot =
            urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Parse(e.to_string()))?;
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        let mut is_child: HashMap<&str, bool> = HashMap::new();
        for j in &robot.joints {
            children.entry(j.parent.link.as_str()).or_default().push(j);
            is_child.insert(j.child.link.as_str(), true);
        }
        for list in children.values_mut() {
            list.sort_by(|a, b| a.name.cmp(&b.name));
        }
        let links: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !is_child.contains_key(l.name.as_str()))
            .collect();
        if roots.len() != 1 {
            return Err(ModelError::RootLinks(roots.len()));
        }
        // An explicit `floating` joint from a massless world link: its child is the base.
        let mut root = roots[0];
        if let Some(list) = children.get(root.name.as_str()) {
            if list.len() == 1
                && list[0].joint_type == urdf_rs::JointType::Floating
                && root.inertial.mass.value == 0.0
            {
                let child = list[0].child.link.as_str();
                root = links
                    .get(child)
                    .ok_or_else(|| ModelError::Tree(child.to_string()))?;
            }
        }
        let mut m = Model {
            name: robot.name.clone(),
            nq: 7,
            nv: 6,
            parent: vec![0],
            joint_placement: vec![SE3::identity()],
            joint_axis: vec![Vector3::zeros()],
            body_inertia: vec![Inertia::zero()],
            joint_names: vec![],
            body_names: vec![root.name.clone()],
            armature: DVector::zeros(0),
            lower_limit: vec![],
            upper_limit: vec![],
            effort_limit: vec![],
            velocity_limit: vec![],
            feet: vec![],
            gravity: Vector3::from(robot::GRAVITY_WORLD),
            dof_parent: vec![],
            dof_ancestors: vec![],
            dof_ancestor_start: vec![],
        };
        let mut frames: HashMap<String, LinkFrame> = HashMap::new();
        let tree = Tree {
            links: &links,
            children: &children,
        };
        tree.visit(
            &mut m,
            &mut frames,
            root.name.as_str(),
            LinkFrame {
                body: 0,
                pose: SE3::identity(),
            },
        )?;
        for f in &options.feet {
            let frame = frames
                .get(f.as_str())
                .ok_or_else(|| ModelError::MissingFoot(f.clone()))?;
            let support = m.support(frame.body);
            m.feet.push(Foot {
                name: f.clone(),
                body: frame.body,
                position: frame.pose.translation,
                radius: options.foot_radius,
                support,
            });
        }
        m.nq = 7 + m.njoints();
        m.nv = 6 + m.njoints();
        m.armature = DVector::from_fn(m.nv, |i, _| if i < 6 { 0.0 } else { options.armature });
        m.dof_parent = (0..m.nv)
            .map(|i| match i {
                0 => usize::MAX,
                1..=5 => i - 1,
                _ => {
                    let p = m.parent[i - 5];
                    if p == 0 {
                        5
                    } else {
                        Model::<f64>::v_index(p)
                    }
                }
            })
            .collect();
        m.index_dof_ancestors();
        Ok(m)
    }
}

/// The parsed URDF, indexed for the traversal.
struct Tree<'a> {
    links: &'a HashMap<&'a str, &'a urdf_rs::Link>,
    children: &'a HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
}

impl Tree<'_> {
    /// Depth-first visit of `name`: merges its inertia into its body, then visits the children in
    /// joint-name order, numbering a new body at each revolute joint.
    fn visit(
        &self,
        m: &mut Model<f64>,
        frames: &mut HashMap<String, LinkFrame>,
        name: &str,
        frame: LinkFrame,
    ) -> Result<(), ModelError> {
        let link = self
            .links
            .get(name)
            .ok_or_else(|| ModelError::Tree(name.to_string()))?;
        if frames.contains_key(name) {
            return Err(ModelError::Tree(name.to_string()));
        }
        m.body_inertia[frame.body] += frame.pose.act_inertia(&inertia_of(link));
        let (body, pose) = (frame.body, frame.pose);
        frames.insert(name.to_string(), frame);
        let Some(list) = self.children.get(name) else {
            return Ok(());
        };
        for j in list {
            let origin = pose * pose_of(&j.origin);
            match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    self.visit(m, frames, &j.child.link, LinkFrame { body, pose: origin })?;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let axis = Vector3::from(j.axis.xyz.0);
                    let n = axis.norm();
                    if n < 1e-12 {
                        return Err(ModelError::ZeroAxis(j.name.clone()));
                    }
                    let k = m.parent.len();
                    m.parent.push(body);
                    m.joint_placement.push(origin);
                    m.joint_axis.push(axis / n);
                    m.body_inertia.push(Inertia::zero());
                    m.joint_names.push(j.name.clone());
                    m.body_names.push(j.child.link.clone());
                    let continuous = j.joint_type == urdf_rs::JointType::Continuous;
                    let (lo, hi) = if continuous {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (j.limit.lower, j.limit.upper)
                    };
                    m.lower_limit.push(lo);
                    m.upper_limit.push(hi);
                    m.effort_limit.push(j.limit.effort);
                    m.velocity_limit.push(j.limit.velocity);
                    self.visit(
                        m,
                        frames,
                        &j.child.link,
                        LinkFrame {
                            body: k,
                            pose: SE3::identity(),
                        },
                    )?;
                }
                _ => {
                    return Err(ModelError::UnsupportedJoint {
                        name: j.name.clone(),
                        kind: format!("{:?}", j.joint_type),
                    })
                }
            }
        }
        Ok(())
    }
}
