//! The simulator's sparse Delassus build (a stop-gap until `dynamics` exposes one over an
//! existing factor) equals `dynamics::delassus`, and with the implicit motor diagonal it equals
//! the dense J (M + D)⁻¹ Jᵀ — for feet, and for body points mixed with them (trunk corners: base
//! columns only; hips, thigh shoulders and knees: part of a leg, sharing it with its foot).

use dynamics::{cholesky, crba, delassus, foot_jacobians, point_jacobian, Data, Model, MotorMap, StanceSet};
use nalgebra::{DMatrix, Matrix3xX, SMatrix};
use robot::NUM_LEGS;
use sim::contact::body::BodyPoints;
use sim::contact::{MAX_CONTACTS, MAX_ROWS};
use sim::delassus::DelassusBuilder;

type Jacobian = SMatrix<f64, MAX_ROWS, 18>;
type Delassus = SMatrix<f64, MAX_ROWS, MAX_ROWS>;

fn tilted_pose(model: &Model, data: &mut Data) -> nalgebra::DVector<f64> {
    let map = MotorMap::new(model).unwrap();
    let mut q = dynamics::stand_configuration(model, data, &map, &[0.1, 0.8, -1.6, -0.2, 1.0, -1.9, 0.05, 0.7, -1.5, 0.0, 1.1, -2.0]).unwrap();
    q[3] = 0.05; // tilt the base
    dynamics::configuration::normalize(model, &mut q).unwrap();
    q
}

/// G from a dense inverse of `m` for the first `rows` rows of `jac`, checked against `g`.
fn assert_dense(g: &Delassus, jac: &Jacobian, m: &DMatrix<f64>, rows: usize) {
    let jd = DMatrix::from_fn(rows, 18, |r, c| jac[(r, c)]);
    let dense = &jd * m.clone().try_inverse().unwrap() * jd.transpose();
    for r in 0..rows {
        for c in 0..rows {
            assert!((g[(r, c)] - dense[(r, c)]).abs() < 1e-10 * (1.0 + dense[(r, c)].abs()), "({r},{c}) {} vs {}", g[(r, c)], dense[(r, c)]);
        }
    }
}

#[test]
fn sparse_delassus_matches_dynamics_and_the_dense_formula() {
    let model = Model::a1().unwrap();
    let mut data = Data::new(&model);
    let q = tilted_pose(&model, &mut data);
    let feet = [0usize, 1, 3];
    let mask = StanceSet::from_mask(0b1011);
    let k = delassus(&model, &mut data, &q, mask).unwrap();
    let reference = data.contact.delassus.clone();
    let mut b = DelassusBuilder::new(&model, &BodyPoints::new(&model).unwrap());
    foot_jacobians(&model, &mut data, &q).unwrap();
    let mut jac = Jacobian::zeros();
    for (s, &f) in feet.iter().enumerate() {
        for a in 0..3 {
            for j in 0..18 {
                jac[(3 * s + a, j)] = data.feet.jacobian[(3 * f + a, j)];
            }
        }
    }
    let mut g = Delassus::zeros();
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
    assert_dense(&g, &jac, &m, 9);
}

#[test]
fn sparse_delassus_of_body_points_and_feet_matches_the_dense_formula() {
    let model = Model::a1().unwrap();
    let mut data = Data::new(&model);
    let q = tilted_pose(&model, &mut data);
    let body = BodyPoints::new(&model).unwrap();
    let mut b = DelassusBuilder::new(&model, &body);
    foot_jacobians(&model, &mut data, &q).unwrap();
    // FL foot, a trunk corner, FL knee, FL thigh shoulder, FR hip, RR knee, RL foot: points of
    // one leg at three depths, base-only points and another leg's.
    let points = [1, NUM_LEGS + 3, NUM_LEGS + 17, NUM_LEGS + 13, NUM_LEGS + 8, NUM_LEGS + 18, 3];
    assert!(points.len() <= MAX_CONTACTS);
    let mut jac = Jacobian::zeros();
    let mut rows = Matrix3xX::zeros(18);
    for (s, &c) in points.iter().enumerate() {
        if c < NUM_LEGS {
            rows.copy_from(&data.feet.jacobian.rows(3 * c, 3));
        } else {
            let i = c - NUM_LEGS;
            point_jacobian(&model, &data, body.body(i), &body.position(i, &data), &mut rows).unwrap();
            // Zero exactly outside the point's support: the sparsity the builder relies on.
            for j in 0..18 {
                if !body.support(i).contains(&j) {
                    assert!(rows.column(j).iter().all(|x| *x == 0.0), "point {i}, column {j}");
                }
            }
        }
        jac.fixed_rows_mut::<3>(3 * s).copy_from(&rows);
    }
    crba(&model, &mut data, &q).unwrap();
    for j in 6..18 {
        data.crba.mass_matrix[(j, j)] += 0.02 + 0.001 * j as f64;
    }
    let m: DMatrix<f64> = data.crba.mass_matrix.clone();
    cholesky(&model, &mut data).unwrap();
    let mut g = Delassus::zeros();
    b.build(&data.crba.ltdl, &jac, &points, &mut g);
    assert_dense(&g, &jac, &m, 3 * points.len());
}
