//! Algebraic identities between the algorithms at random states: ABA inverts RNEA, ABA agrees
//! with `M q̈ + b = τ`, M is symmetric positive definite and its tree-sparse factor solves it,
//! external forces enter RNEA and ABA the same way. A wrong sign or frame in any one algorithm
//! breaks at least one identity.

mod common;

use dynamics::spatial::Force;
use dynamics::{
    aba, aba_with_forces, cholesky, crba, mass_solve_in_place, nonlinear_effects, rnea,
    rnea_with_forces,
};
use nalgebra::{DVector, Vector3};

#[test]
fn aba_of_rnea_returns_the_acceleration() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(1);
    for _ in 0..50 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let a = common::random_v(&model, &mut rng, 5.0);
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
        let ddq = aba(&model, &mut data, &q, &v, &tau).unwrap();
        assert!(
            common::rel_err(ddq.as_slice(), a.as_slice()) < 1e-9,
            "{ddq} vs {a}"
        );
    }
}

#[test]
fn mass_matrix_times_aba_plus_bias_is_tau() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(2);
    for _ in 0..50 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let tau = common::random_tau(&model, &mut rng);
        let ddq = aba(&model, &mut data, &q, &v, &tau).unwrap().clone();
        let b = nonlinear_effects(&model, &mut data, &q, &v)
            .unwrap()
            .clone();
        let m = crba(&model, &mut data, &q).unwrap();
        let lhs = m * &ddq + b;
        assert!(common::rel_err(lhs.as_slice(), tau.as_slice()) < 1e-9);
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_ltdl_solves_it() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(3);
    for _ in 0..50 {
        let q = common::random_q(&model, &mut rng);
        let m = crba(&model, &mut data, &q).unwrap().clone();
        assert!((&m - m.transpose()).amax() < 1e-14);
        let eig = m.clone().symmetric_eigen();
        assert!(
            eig.eigenvalues.min() > 1e-4,
            "min eigenvalue {}",
            eig.eigenvalues.min()
        );
        cholesky(&model, &mut data).unwrap();
        let b = common::random_v(&model, &mut rng, 1.0);
        let mut x = b.clone();
        mass_solve_in_place(&model, &data, &mut x).unwrap();
        assert!(common::rel_err((&m * &x).as_slice(), b.as_slice()) < 1e-10);
    }
}

#[test]
fn external_forces_enter_rnea_and_aba_consistently() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(4);
    for _ in 0..20 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let a = common::random_v(&model, &mut rng, 3.0);
        let fext: Vec<Force<f64>> = (0..model.nbodies())
            .map(|_| {
                let f = common::random_v(&model, &mut rng, 10.0);
                Force::new(
                    Vector3::new(f[0], f[1], f[2]),
                    Vector3::new(f[3], f[4], f[5]),
                )
            })
            .collect();
        let tau = rnea_with_forces(&model, &mut data, &q, &v, &a, &fext)
            .unwrap()
            .clone();
        let ddq = aba_with_forces(&model, &mut data, &q, &v, &tau, &fext).unwrap();
        assert!(common::rel_err(ddq.as_slice(), a.as_slice()) < 1e-9);
        // And RNEA with forces differs from RNEA without by −Σ Jᵀ f: check at least that it moves.
        let tau0 = rnea(&model, &mut data, &q, &v, &a).unwrap();
        assert!((tau0 - &tau).amax() > 1e-3);
    }
}

#[test]
fn wrong_lengths_and_zero_quaternion_are_typed_errors() {
    let (model, mut data) = common::a1();
    let q = dynamics::neutral(&model);
    let v = DVector::zeros(model.nv);
    let short = DVector::zeros(model.nv - 1);
    assert!(matches!(
        rnea(&model, &mut data, &q, &v, &short),
        Err(dynamics::DynamicsError::Dimension { what: "a", .. })
    ));
    assert!(matches!(
        aba(&model, &mut data, &short, &v, &v),
        Err(dynamics::DynamicsError::Dimension { what: "q", .. })
    ));
    let mut zq = q.clone();
    zq.rows_mut(3, 4).fill(0.0);
    assert_eq!(
        crba(&model, &mut data, &zq).unwrap_err(),
        dynamics::DynamicsError::ZeroQuaternion
    );
    let bad = dynamics::StanceSet::from_mask(0b10000);
    assert!(matches!(
        dynamics::stance_dynamics(&model, &mut data, &q, &v, &v, bad),
        Err(dynamics::DynamicsError::BadStance(_))
    ));
}

#[test]
fn foot_forces_as_body_wrenches_equal_jacobian_transpose_forces() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(5);
    let q = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 1.0);
    let a = common::random_v(&model, &mut rng, 1.0);
    let forces = DVector::from_fn(12, |i, _| (i as f64 * 0.7).sin() * 30.0);
    let jac = dynamics::foot_jacobians(&model, &mut data, &q)
        .unwrap()
        .clone();
    let mut fext = vec![Force::zero(); model.nbodies()];
    dynamics::foot_forces_to_wrenches(&model, &data, &forces, &mut fext).unwrap();
    let with = rnea_with_forces(&model, &mut data, &q, &v, &a, &fext)
        .unwrap()
        .clone();
    let without = rnea(&model, &mut data, &q, &v, &a).unwrap();
    let expected = without - jac.transpose() * &forces;
    assert!(common::rel_err(with.as_slice(), expected.as_slice()) < 1e-10);
}

#[test]
fn data_built_for_another_model_is_a_typed_error() {
    let (model, _) = common::a1();
    let arm = dynamics::Model::from_urdf_str(
        include_str!("data/arm.urdf"),
        &dynamics::ModelOptions {
            feet: vec![],
            foot_radius: 0.0,
            armature: 0.0,
        },
    )
    .unwrap();
    let mut wrong = dynamics::Data::new(&arm);
    let q = dynamics::neutral(&model);
    let v = DVector::zeros(model.nv);
    let e = Err(dynamics::DynamicsError::DataMismatch);
    assert_eq!(crba(&model, &mut wrong, &q).map(|_| ()), e);
    assert_eq!(aba(&model, &mut wrong, &q, &v, &v).map(|_| ()), e);
    assert_eq!(rnea(&model, &mut wrong, &q, &v, &v).map(|_| ()), e);
    assert_eq!(
        dynamics::foot_positions(&model, &mut wrong, &q).map(|_| ()),
        e
    );
    assert_eq!(
        dynamics::stance_dynamics(&model, &mut wrong, &q, &v, &v, dynamics::StanceSet::ALL4)
            .map(|_| ()),
        e
    );
    assert_eq!(
        dynamics::impact_map(&model, &mut wrong, &q, &v, dynamics::StanceSet::ALL4).map(|_| ()),
        e
    );
    assert_eq!(
        dynamics::stand_torques(&model, &mut wrong, &q, dynamics::StanceSet::ALL4).map(|_| ()),
        e
    );
    assert_eq!(
        dynamics::centroidal(&model, &mut wrong, &q, &v).map(|_| ()),
        e
    );
}
