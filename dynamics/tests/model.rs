//! The shipped URDF agrees with the `robot` crate (the one place limits and armature are
//! defined), the motor permutation is a bijection onto the model's joints, and other URDFs with
//! a floating base and revolute joints load (fixed chains merged, rpy origins, continuous joints).

mod common;

use dynamics::{aba, rnea, Model, ModelError, ModelOptions, MotorMap};
use nalgebra::DVector;
use robot::{joint_range, motor_leg_joint, MOTOR_NAMES, NUM_MOTORS};

#[test]
fn urdf_limits_and_armature_agree_with_the_robot_crate() {
    let (model, _) = common::a1();
    let map = MotorMap::new(&model).unwrap();
    for i in 0..NUM_MOTORS {
        let j = map.body_of_motor[i] - 1;
        assert_eq!(model.joint_names[j], MOTOR_NAMES[i]);
        let (lo, hi) = joint_range(motor_leg_joint(i).1);
        assert!(
            (model.lower_limit[j] - lo).abs() < 1e-9 && (model.upper_limit[j] - hi).abs() < 1e-9,
            "{}",
            MOTOR_NAMES[i]
        );
        assert_eq!(model.effort_limit[j], robot::TORQUE_LIMIT);
        assert_eq!(model.velocity_limit[j], robot::VELOCITY_LIMIT);
        assert_eq!(model.armature[map.v_index(i)], robot::ARMATURE);
    }
    assert_eq!((model.nq, model.nv), (robot::NQ, robot::NV));
    for (i, f) in model.feet.iter().enumerate() {
        assert_eq!(f.name, robot::FOOT_NAMES[i]);
        assert_eq!(f.radius, robot::FOOT_RADIUS);
    }
}

#[test]
fn the_a1_has_the_2022_unitree_mass() {
    let (model, _) = common::a1();
    // 12.776 kg of links (const.xacro 2022-02) + 0.001 kg IMU.
    assert!((model.total_mass() - 12.777).abs() < 1e-9);
}

#[test]
fn motor_map_is_pinocchios_alphabetical_order() {
    let (model, _) = common::a1();
    let map = MotorMap::new(&model).unwrap();
    // SDK FR, FL, RR, RL -> model FL(1..4), FR(4..7), RL(7..10), RR(10..13).
    assert_eq!(map.body_of_motor, [4, 5, 6, 1, 2, 3, 10, 11, 12, 7, 8, 9]);
    let motors: [f64; 12] = std::array::from_fn(|i| i as f64);
    let mut q = dynamics::neutral(&model);
    map.motors_to_q(&motors, &mut q).unwrap();
    assert_eq!(map.q_to_motors(&q).unwrap(), motors);
    assert!(map.q_to_motors(&DVector::<f64>::zeros(3)).is_err());
}

/// A small tree: fixed joints with rpy origins, a continuous joint with an oblique axis.
const ARM: &str = include_str!("data/arm.urdf");

#[test]
fn any_floating_base_urdf_with_revolute_joints_loads() {
    let opts = ModelOptions {
        feet: vec!["tip".into()],
        foot_radius: 0.01,
        armature: 0.0,
    };
    let model = Model::from_urdf_str(ARM, &opts).unwrap();
    assert_eq!((model.nq, model.nv), (9, 8));
    // Siblings by joint name: a_joint (on root) before b_joint (via the fixed plate).
    assert_eq!(model.joint_names, vec!["a_joint", "b_joint"]);
    assert_eq!(model.parent, vec![0, 0, 0]);
    assert!((model.total_mass() - 4.2).abs() < 1e-12);
    assert_eq!(model.feet[0].body, 2);
    let mut data = dynamics::Data::new(&model);
    let mut rng = common::rng(9);
    for _ in 0..10 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 1.0);
        let a = common::random_v(&model, &mut rng, 1.0);
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
        let ddq = aba(&model, &mut data, &q, &v, &tau).unwrap();
        assert!(common::rel_err(ddq.as_slice(), a.as_slice()) < 1e-9);
    }
}

#[test]
fn bad_urdfs_are_typed_errors() {
    let opts = ModelOptions {
        feet: vec![],
        foot_radius: 0.0,
        armature: 0.0,
    };
    assert!(matches!(
        Model::from_urdf_str("<robot", &opts),
        Err(ModelError::Parse(_))
    ));
    let prismatic = ARM.replace(r#"type="continuous""#, r#"type="prismatic""#);
    assert!(matches!(
        Model::from_urdf_str(&prismatic, &opts),
        Err(ModelError::UnsupportedJoint { .. })
    ));
    let missing = ModelOptions {
        feet: vec!["nope".into()],
        ..opts.clone()
    };
    assert!(matches!(
        Model::from_urdf_str(ARM, &missing),
        Err(ModelError::MissingFoot(_))
    ));
    let model = Model::from_urdf_str(ARM, &opts).unwrap();
    assert!(matches!(
        MotorMap::new(&model),
        Err(ModelError::MissingJoint(_))
    ));
}

#[test]
fn an_explicit_floating_joint_from_a_world_link_is_the_free_flyer() {
    let opts = ModelOptions {
        feet: vec!["tip".into()],
        foot_radius: 0.01,
        armature: 0.0,
    };
    let plain = Model::from_urdf_str(ARM, &opts).unwrap();
    let with_world = ARM.replacen(
        "<robot name=\"arm\">",
        "<robot name=\"arm\"><link name=\"world\"/><joint name=\"float\" type=\"floating\"><parent link=\"world\"/><child link=\"root\"/></joint>",
        1,
    );
    let model = Model::from_urdf_str(&with_world, &opts).unwrap();
    assert_eq!(model.joint_names, plain.joint_names);
    assert_eq!(model.body_names[0], "root");
    assert!((model.total_mass() - plain.total_mass()).abs() < 1e-15);
}
