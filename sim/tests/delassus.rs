//! The simulator's sparse Delassus build (a stop-gap until `dynamics` exposes one over an
//! existing factor) equals `dynamics::delassus`, and with the implicit motor diagonal it equals
//! the dense J (M + D)⁻¹ Jᵀ.

use dynamics::{cholesky, crba, delassus, foot_jacobians, Data, Model, MotorMap, StanceSet};
use nalgebra::{DMatrix, SMatrix};
use sim::delassus::DelassusBuilder;

#[test]
fn sparse_delassus_matches_dynamics_and_the_dense_formula() {
    let model = Model::a1().unwrap();
    let mut data = Data::new(&model);
    let map = MotorMap::new(&model).unwrap();
    let mut q = dynamics::stand_configuration(&model, &mut data, &map, &[0.1, 0.8, -1.6, -0.2, 1.0, -1.9, 0.05, 0.7, -1.5, 0.0, 1.1, -2.0]).unwrap();
    q[3] = 0.05; // tilt the base
    dynamics::configuration::normalize(&model, &mut q).unwrap();
    let feet = [0usize, 1, 3];
    let mask = StanceSet::from_mask(0b1011);
    let k = delassus(&model, &mut data, &q, mask).unwrap();
    let reference = data.contact.delassus.clone();
    let mut b = DelassusBuilder::new(&model);
    foot_jacobians(&model, &mut data, &q).unwrap();
    let mut jac = SMatrix::<f64, 12, 18>::zeros();
    for (s, &f) in feet.iter().enumerate() {
        for a in 0..3 {
            for j in 0..18 {
                jac[(3 * s + a, j)] = data.feet.jacobian[(3 * f + a, j)];
            }
        }
    }
    let mut g = SMatrix::<f64, 12, 12>::zeros();
    crba(&model, &mut data, &q).unwrap();
    cholesky(&model, &mut data).unwrap();
    b.build(&data.crba.ltdl, &jac, &feet, &mut g);
    for r in 0..k {
        for c in 0..=r {
            assert!((g[(r, c)] - reference[(r, c)]).abs() < 1e-12 * (1.0 + reference[(r, c)].abs()), "({r},{c})");
        }
    }
    // With a diagonal added (the implicit motor terms) against a dense inverse.
    crba(&model, &mut data, &q).unwrap();
    for j in 6..18 {
        data.crba.mass_matrix[(j, j)] += 0.02 + 0.001 * j as f64;
    }
    let m: DMatrix<f64> = data.crba.mass_matrix.clone();
    cholesky(&model, &mut data).unwrap();
    b.build(&data.crba.ltdl, &jac, &feet, &mut g);
    let jd = DMatrix::from_fn(9, 18, |r, c| jac[(r, c)]);
    let dense = &jd * m.try_inverse().unwrap() * jd.transpose();
    for r in 0..9 {
        for c in 0..9 {
            assert!((g[(r, c)] - dense[(r, c)]).abs() < 1e-10 * (1.0 + dense[(r, c)].abs()), "({r},{c}) {} vs {}", g[(r, c)], dense[(r, c)]);
        }
    }
}
