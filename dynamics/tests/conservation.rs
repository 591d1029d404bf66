//! Conservation laws of the unforced robot, integrated with classical RK4 in coordinates
//! (quaternion kinematics `q̇ = ½ q ⊗ ω`): in free fall (gravity, zero torque) total energy is
//! conserved; in zero gravity a spinning, flailing robot keeps its linear and angular momentum
//! about the CoM. A wrong Coriolis term or gravity frame in ABA drifts these by orders of
//! magnitude more than the integrator error.

mod common;

use dynamics::lie::so3::{quaternion_mul, quaternion_to_matrix};
use dynamics::{aba, centroidal, kinetic_energy, potential_energy, Data, Model};
use nalgebra::{DVector, Vector3, Vector4};

/// Time derivative of the coordinate state (q, v) under zero torque.
fn deriv(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> (DVector<f64>, DVector<f64>) {
    let tau = DVector::zeros(model.nv);
    let ddq = aba(model, data, q, v, &tau).unwrap().clone();
    let mut dq = DVector::zeros(model.nq);
    let quat = Vector4::new(q[3], q[4], q[5], q[6]);
    let r = quaternion_to_matrix(&quat);
    let pdot = r * Vector3::new(v[0], v[1], v[2]);
    let qdot = quaternion_mul(&quat, &Vector4::new(v[3], v[4], v[5], 0.0)) * 0.5;
    dq.rows_mut(0, 3).copy_from(&pdot);
    dq.rows_mut(3, 4).copy_from(&qdot);
    for i in 7..model.nq {
        dq[i] = v[i - 1];
    }
    (dq, ddq)
}

fn rk4(model: &Model, data: &mut Data, q: &mut DVector<f64>, v: &mut DVector<f64>, dt: f64) {
    let (k1q, k1v) = deriv(model, data, q, v);
    let (k2q, k2v) = deriv(
        model,
        data,
        &(&*q + &k1q * (dt / 2.0)),
        &(&*v + &k1v * (dt / 2.0)),
    );
    let (k3q, k3v) = deriv(
        model,
        data,
        &(&*q + &k2q * (dt / 2.0)),
        &(&*v + &k2v * (dt / 2.0)),
    );
    let (k4q, k4v) = deriv(model, data, &(&*q + &k3q * dt), &(&*v + &k3v * dt));
    *q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
    *v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
    dynamics::configuration::normalize(model, q).unwrap();
}

#[test]
fn free_fall_conserves_total_energy() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(11);
    let mut q = common::random_q(&model, &mut rng);
    let mut v = common::random_v(&model, &mut rng, 2.0);
    let energy = |data: &mut Data, q: &DVector<f64>, v: &DVector<f64>| {
        kinetic_energy(&model, data, q, v).unwrap() + potential_energy(&model, data, q).unwrap()
    };
    let e0 = energy(&mut data, &q, &v);
    let ke0 = kinetic_energy(&model, &mut data, &q, &v).unwrap();
    for _ in 0..500 {
        rk4(&model, &mut data, &mut q, &mut v, 1e-3);
    }
    let e1 = energy(&mut data, &q, &v);
    // The robot fell and the legs moved: kinetic energy changed a lot, the total did not.
    assert!((kinetic_energy(&model, &mut data, &q, &v).unwrap() - ke0).abs() > 1.0);
    assert!(
        (e1 - e0).abs() < 1e-6 * ke0.max(1.0),
        "energy drift {} of {}",
        e1 - e0,
        e0
    );
}

#[test]
fn free_floating_spin_conserves_momentum() {
    let (mut model, _) = common::a1();
    model.gravity = Vector3::zeros();
    let mut data = Data::new(&model);
    let mut rng = common::rng(12);
    let mut q = common::random_q(&model, &mut rng);
    let mut v = common::random_v(&model, &mut rng, 3.0);
    let h0 = centroidal(&model, &mut data, &q, &v).unwrap();
    let (l0, p0, com0) = (h0.angular_momentum, h0.linear_momentum, h0.com);
    assert!(l0.norm() > 0.1);
    for _ in 0..500 {
        rk4(&model, &mut data, &mut q, &mut v, 1e-3);
    }
    let h1 = centroidal(&model, &mut data, &q, &v).unwrap();
    assert!(
        (h1.angular_momentum - l0).norm() < 1e-8 * l0.norm().max(1.0),
        "{} vs {}",
        h1.angular_momentum,
        l0
    );
    assert!((h1.linear_momentum - p0).norm() < 1e-8 * p0.norm().max(1.0));
    // The CoM moves on a straight line at p/m.
    let expected = com0 + p0 / h1.mass * 0.5;
    assert!((h1.com - expected).norm() < 1e-7);
}
