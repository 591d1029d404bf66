//! Stance dynamics, the impact map and the stand helpers, checked against their defining
//! properties: stance feet do not accelerate (`J q̈ + J̇ v = 0`) and M q̈ + b = τ + Jᵀλ; after an
//! impact the feet in the set have zero velocity and kinetic energy never increases; the stand
//! torques hold the robot still on four feet.

mod common;

use dynamics::{
    centroidal, crba, foot_kinematics, foot_positions, impact_map, kinetic_energy,
    nonlinear_effects, stance_dynamics, stand_configuration, stand_torques, MotorMap, StanceSet,
};
use nalgebra::DVector;

#[test]
fn stance_feet_do_not_accelerate_and_forces_balance() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(21);
    for n in 0..64 {
        let stance = StanceSet::from_mask((n % 15 + 1) as u32);
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let tau = common::random_tau(&model, &mut rng);
        let sol = stance_dynamics(&model, &mut data, &q, &v, &tau, stance).unwrap();
        let (ddq, force) = (sol.ddq.clone(), sol.force.clone());
        foot_kinematics(&model, &mut data, &q, &v).unwrap();
        let acc = &data.feet.jacobian * &ddq + &data.feet.drift;
        for f in 0..4 {
            let a = acc.rows(3 * f, 3).norm();
            if stance.contains(f) {
                assert!(a < 1e-8, "stance foot {f} accelerates {a}");
            } else {
                assert!(force.rows(3 * f, 3).norm() == 0.0);
            }
        }
        let jt_lambda = data.feet.jacobian.transpose() * &force;
        // all_terms leaves the same M, b and Jacobian.
        dynamics::all_terms(&model, &mut data, &q, &v).unwrap();
        assert!((data.feet.jacobian.transpose() * &force - &jt_lambda).amax() < 1e-12);
        let mut x = &data.crba.mass_matrix * &ddq + &data.rnea.nle - &tau - &jt_lambda;
        assert!(x.amax() < 1e-8 * tau.amax().max(1.0));
        dynamics::mass_solve_in_place(&model, &data, &mut x).unwrap();
        assert!(x.amax() < 1e-7, "M⁻¹ of a zero residual is zero");
        let b = nonlinear_effects(&model, &mut data, &q, &v)
            .unwrap()
            .clone();
        let m = crba(&model, &mut data, &q).unwrap();
        let residual = m * &ddq + b - &tau - jt_lambda;
        assert!(residual.amax() < 1e-8 * tau.amax().max(1.0));
    }
}

#[test]
fn impact_stops_the_feet_and_never_adds_energy() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(22);
    for n in 0..64 {
        let stance = StanceSet::from_mask((n % 15 + 1) as u32);
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let ke0 = kinetic_energy(&model, &mut data, &q, &v).unwrap();
        let v_plus = impact_map(&model, &mut data, &q, &v, stance)
            .unwrap()
            .v_plus
            .clone();
        let ke1 = kinetic_energy(&model, &mut data, &q, &v_plus).unwrap();
        assert!(ke1 <= ke0 + 1e-12, "energy grew {ke0} -> {ke1}");
        assert!(ke1 < ke0 - 1e-6, "a generic impact dissipates energy");
        foot_kinematics(&model, &mut data, &q, &v_plus).unwrap();
        for f in 0..4 {
            if stance.contains(f) {
                assert!(data.feet.velocity[f].norm() < 1e-9);
            }
        }
        // Applying the map twice changes nothing (a projection).
        let twice = impact_map(&model, &mut data, &q, &v_plus, stance)
            .unwrap()
            .v_plus
            .clone();
        assert!((twice - &v_plus).amax() < 1e-9);
    }
}

#[test]
fn stand_torques_hold_the_stand_pose_on_four_feet() {
    let (model, mut data) = common::a1();
    let map = MotorMap::new(&model).unwrap();
    let q = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE).unwrap();
    // Feet touch the ground.
    let feet = foot_positions(&model, &mut data, &q).unwrap();
    for p in feet {
        assert!((p.z - robot::FOOT_RADIUS).abs() < 1e-12);
    }
    assert!(q[2] > 0.2 && q[2] < 0.35, "stand height {}", q[2]);
    let tau = stand_torques(&model, &mut data, &q, StanceSet::ALL4)
        .unwrap()
        .clone();
    assert!(
        tau.rows(0, 6).amax() < 1e-6,
        "base residual {}",
        tau.rows(0, 6)
    );
    let weight = model.total_mass() * 9.81;
    let fz: f64 = (0..4).map(|f| data.helpers.stand_force[3 * f + 2]).sum();
    assert!((fz - weight).abs() < 1e-6);
    // With these torques the stance dynamics at rest is still: q̈ = 0.
    let mut t = tau.clone();
    t.rows_mut(0, 6).fill(0.0);
    let ddq = stance_dynamics(
        &model,
        &mut data,
        &q,
        &DVector::zeros(model.nv),
        &t,
        StanceSet::ALL4,
    )
    .unwrap()
    .ddq
    .clone();
    assert!(ddq.amax() < 1e-6, "{ddq}");
    // Joint torques are mirror-symmetric and well inside the limit.
    let motors = map.v_to_motors(&tau).unwrap();
    assert!((motors[0] + motors[3]).abs() < 0.1 && (motors[1] - motors[4]).abs() < 0.2);
    assert!(motors.iter().all(|t| t.abs() < robot::TORQUE_LIMIT / 2.0));
    // Two diagonal feet cannot hold a static pose: the base residual is reported.
    let two = StanceSet::from_legs(&[robot::Leg::FrontRight, robot::Leg::RearLeft]);
    let tau2 = stand_torques(&model, &mut data, &q, two).unwrap();
    assert!(tau2.rows(0, 6).amax() > 1e-3);
}

#[test]
fn centroidal_quantities_at_the_stand_pose() {
    let (model, mut data) = common::a1();
    let map = MotorMap::new(&model).unwrap();
    let q = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE).unwrap();
    let c = centroidal(&model, &mut data, &q, &DVector::zeros(model.nv)).unwrap();
    assert!((c.mass - 12.777).abs() < 1e-9);
    assert!(c.com.x.abs() < 0.02 && c.com.y.abs() < 0.01 && c.com.z > 0.2);
    let i = c.inertia_com;
    assert!((i - i.transpose()).amax() < 1e-12);
    assert!(i[(0, 0)] > 0.01 && i[(1, 1)] > i[(0, 0)] && i[(2, 2)] > i[(0, 0)]);
    assert!(c.linear_momentum.norm() == 0.0 && c.angular_momentum.norm() == 0.0);
}

#[test]
fn delassus_is_j_minv_jt() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(23);
    for mask in 1..16u32 {
        let q = common::random_q(&model, &mut rng);
        let stance = StanceSet::from_mask(mask);
        let rows = dynamics::delassus(&model, &mut data, &q, stance).unwrap();
        assert_eq!(rows, 3 * stance.len());
        let minv = crba(&model, &mut data, &q)
            .unwrap()
            .clone()
            .try_inverse()
            .unwrap();
        dynamics::foot_jacobians(&model, &mut data, &q).unwrap();
        let idx: Vec<usize> = (0..12).filter(|r| stance.contains(r / 3)).collect();
        let j = data.feet.jacobian.select_rows(&idx);
        let g = &j * minv * j.transpose();
        dynamics::delassus(&model, &mut data, &q, stance).unwrap();
        for r in 0..rows {
            for s in 0..=r {
                assert!((data.contact.delassus[(r, s)] - g[(r, s)]).abs() < 1e-10);
            }
        }
    }
}

#[test]
fn leg_kinematics_in_the_base_frame_compose_to_the_world_velocity() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(24);
    for _ in 0..10 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 1.0);
        dynamics::foot_kinematics_in_base(&model, &mut data, &q, &v).unwrap();
        let (rel, vel_b, jb) = (
            data.feet.position_in_base.clone(),
            data.feet.velocity_in_base.clone(),
            data.feet.jacobian_in_base.clone(),
        );
        foot_kinematics(&model, &mut data, &q, &v).unwrap();
        let base = dynamics::configuration::base_placement(&q).unwrap();
        let (vl, w) = (
            nalgebra::Vector3::new(v[0], v[1], v[2]),
            nalgebra::Vector3::new(v[3], v[4], v[5]),
        );
        for f in 0..4 {
            // v_foot = R (v_base + ω × p_rel + ṗ_rel).
            let expected = base.rotation * (vl + w.cross(&rel[f]) + vel_b[f]);
            assert!((expected - data.feet.velocity[f]).norm() < 1e-12);
            assert!((base.act_point(&rel[f]) - data.feet.position[f]).norm() < 1e-12);
            let jv = jb.rows(3 * f, 3) * &v;
            assert!((jv - vel_b[f]).norm() < 1e-12);
        }
    }
}
