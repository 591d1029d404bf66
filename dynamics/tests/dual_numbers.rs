//! The algorithms are generic over the scalar: run on num-dual's `Dual64` they give exact
//! directional derivatives. Here the foot Jacobian (analytical) is compared with the dual-number
//! derivative of the foot positions along a tangent direction, and `M` with the derivative of
//! RNEA along `a` — the oracle that the derivative half of the crate (issue 6) will use.

mod common;

use dynamics::{crba, foot_jacobians, foot_positions, integrate, rnea, Data, Model};
use nalgebra::DVector;
use num_dual::Dual64;

#[test]
fn foot_jacobian_equals_the_dual_number_derivative_of_foot_positions() {
    let (model, mut data) = common::a1();
    let dmodel: Model<Dual64> = model.cast();
    let mut ddata = Data::new(&dmodel);
    let mut rng = common::rng(31);
    for _ in 0..10 {
        let q = common::random_q(&model, &mut rng);
        let dir = common::random_v(&model, &mut rng, 1.0);
        let jac = foot_jacobians(&model, &mut data, &q).unwrap().clone();
        // q(ε) = q ⊕ ε·dir, evaluated with a dual ε.
        let dq: DVector<Dual64> = q.map(Dual64::from_re);
        let ddir: DVector<Dual64> = dir.map(|x| Dual64::new(0.0, x));
        let mut qe = dq.clone();
        integrate(&dmodel, &dq, &ddir, &mut qe).unwrap();
        let feet = foot_positions(&dmodel, &mut ddata, &qe).unwrap();
        let expected = &jac * &dir;
        for f in 0..4 {
            for c in 0..3 {
                assert!((feet[f][c].eps - expected[3 * f + c]).abs() < 1e-12);
                assert!((feet[f][c].re - data.feet.position[f][c]).abs() < 1e-15);
            }
        }
    }
}

#[test]
fn mass_matrix_equals_the_dual_number_derivative_of_rnea_in_a() {
    let (model, mut data) = common::a1();
    let dmodel: Model<Dual64> = model.cast();
    let mut ddata = Data::new(&dmodel);
    let mut rng = common::rng(32);
    let q = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 1.0);
    let m = crba(&model, &mut data, &q).unwrap().clone();
    for i in 0..model.nv {
        let a = DVector::from_fn(model.nv, |j, _| {
            Dual64::new(0.0, if i == j { 1.0 } else { 0.0 })
        });
        let tau = rnea(
            &dmodel,
            &mut ddata,
            &q.map(Dual64::from_re),
            &v.map(Dual64::from_re),
            &a,
        )
        .unwrap();
        for j in 0..model.nv {
            assert!((tau[j].eps - m[(j, i)]).abs() < 1e-12);
        }
    }
}

#[test]
fn aba_derivative_in_tau_is_the_inverse_mass_matrix() {
    let (model, mut data) = common::a1();
    let dmodel: Model<Dual64> = model.cast();
    let mut ddata = Data::new(&dmodel);
    let mut rng = common::rng(33);
    let q = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 1.0);
    let tau = common::random_tau(&model, &mut rng);
    let minv = crba(&model, &mut data, &q)
        .unwrap()
        .clone()
        .try_inverse()
        .unwrap();
    let (dq, dv) = (q.map(Dual64::from_re), v.map(Dual64::from_re));
    for i in 0..model.nv {
        let dtau = DVector::from_fn(model.nv, |j, _| {
            Dual64::new(tau[j], if i == j { 1.0 } else { 0.0 })
        });
        let ddq = dynamics::aba(&dmodel, &mut ddata, &dq, &dv, &dtau).unwrap();
        for j in 0..model.nv {
            assert!((ddq[j].eps - minv[(j, i)]).abs() < 1e-9 * minv.amax());
        }
    }
}
