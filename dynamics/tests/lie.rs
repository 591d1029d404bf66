//! SO(3)/SE(3) exp/log round trips and right Jacobians (property tests), and the configuration
//! manifold's `integrate`/`difference` pair. Jacobians are checked against central finite
//! differences of `log(exp(ξ)⁻¹ exp(ξ + h e_i)) / h`.

use dynamics::lie::{exp3, exp6, jexp3, jexp6, jlog3, jlog6, log3, log6};
use dynamics::spatial::{Motion, SE3};
use dynamics::{difference, integrate, Model};
use nalgebra::{DVector, Matrix3, Matrix6, Vector3, Vector6};
use proptest::prelude::*;

fn vec3(max: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-max..max).prop_map(Vector3::from)
}

fn twist(max_angle: f64) -> impl Strategy<Value = Motion<f64>> {
    (vec3(2.0), vec3(max_angle / 3f64.sqrt())).prop_map(|(l, a)| Motion::new(l, a))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn so3_log_inverts_exp(w in vec3(1.7)) {
        let r = exp3(&w);
        prop_assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-12);
        prop_assert!((log3(&r) - w).amax() < 1e-10);
    }

    #[test]
    fn se3_log_inverts_exp(xi in twist(3.0)) {
        let back = log6(&exp6(&xi));
        prop_assert!((back.to_vector() - xi.to_vector()).amax() < 1e-9, "{:?} vs {:?}", back, xi);
    }

    #[test]
    fn se3_exp_inverts_log_near_identity_and_far(xi in twist(3.0)) {
        let m = exp6(&xi);
        let m2 = exp6(&log6(&m));
        prop_assert!((m2.rotation - m.rotation).amax() < 1e-10 && (m2.translation - m.translation).amax() < 1e-10);
    }

    #[test]
    fn so3_right_jacobian_matches_finite_differences(w in vec3(1.7)) {
        let h = 1e-6;
        let r0 = exp3(&w);
        let mut fd = Matrix3::zeros();
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = h;
            let d = (log3(&(r0.transpose() * exp3(&(w + e)))) - log3(&(r0.transpose() * exp3(&(w - e))))) / (2.0 * h);
            fd.set_column(i, &d);
        }
        prop_assert!((jexp3(&w) - fd).amax() < 1e-7);
        prop_assert!((jlog3(&w) * jexp3(&w) - Matrix3::identity()).amax() < 1e-9);
    }

    #[test]
    fn se3_right_jacobian_matches_finite_differences(xi in twist(3.0)) {
        let h = 1e-6;
        let m0 = exp6(&xi);
        let mut fd = Matrix6::zeros();
        for i in 0..6 {
            let mut e = Vector6::zeros();
            e[i] = h;
            let p = exp6(&Motion::from_vector(&(xi.to_vector() + e)));
            let m = exp6(&Motion::from_vector(&(xi.to_vector() - e)));
            let d = (log6(&(m0.inverse() * p)).to_vector() - log6(&(m0.inverse() * m)).to_vector()) / (2.0 * h);
            fd.set_column(i, &d);
        }
        prop_assert!((jexp6(&xi) - fd).amax() < 1e-6, "{}", jexp6(&xi) - fd);
        prop_assert!((jlog6(&m0) * jexp6(&xi) - Matrix6::identity()).amax() < 1e-8);
    }
}

#[test]
fn small_angle_branches_are_continuous() {
    for &t in &[0.0, 1e-9, 1e-5, 0.099, 0.101, 0.5] {
        let xi = Motion::new(
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(t, -0.5 * t, 0.25 * t),
        );
        let back = log6(&exp6(&xi));
        assert!(
            (back.to_vector() - xi.to_vector()).amax() < 1e-12,
            "t = {t}"
        );
        // Jexp6 varies smoothly across the series/closed-form switch.
        let j1 = jexp6(&xi);
        let j2 = jexp6(&Motion::new(xi.linear, xi.angular * (1.0 + 1e-7)));
        assert!((j1 - j2).amax() < 1e-6, "t = {t}");
    }
    let m: SE3<f64> = SE3::identity();
    assert!(log6(&m).to_vector().amax() == 0.0);
}

#[test]
fn integrate_and_difference_are_inverse() {
    let model = Model::a1().unwrap();
    let mut q0 = dynamics::neutral(&model);
    q0[0] = 0.3;
    q0.rows_mut(3, 4)
        .copy_from(&nalgebra::Vector4::new(0.1, -0.3, 0.2, 0.9).normalize());
    let v = DVector::from_fn(model.nv, |i, _| ((i as f64) * 0.37).sin());
    let mut q1 = DVector::zeros(model.nq);
    integrate(&model, &q0, &v, &mut q1).unwrap();
    let mut d = DVector::zeros(model.nv);
    difference(&model, &q0, &q1, &mut d).unwrap();
    assert!((d - &v).amax() < 1e-12);
    // The base moves by world_M_base · exp6(v_base).
    let m0 = dynamics::configuration::base_placement(&q0).unwrap();
    let m1 = dynamics::configuration::base_placement(&q1).unwrap();
    let expected = m0
        * exp6(&Motion::new(
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        ));
    assert!(
        (m1.rotation - expected.rotation).amax() < 1e-12
            && (m1.translation - expected.translation).amax() < 1e-12
    );
}
