//! Criterion benchmarks of the hot-path algorithms on the A1 at a fixed random state
//! (`cargo bench -p dynamics`). The example `bench` gives the same figures as JSON.

use criterion::{criterion_group, criterion_main, Criterion};
use dynamics::*;
use nalgebra::DVector;
use std::hint::black_box;

fn state(model: &Model) -> (DVector<f64>, DVector<f64>, DVector<f64>, DVector<f64>) {
    let mut q = neutral(model);
    q[2] = 0.3;
    q.rows_mut(3, 4)
        .copy_from(&nalgebra::Vector4::new(0.1, -0.2, 0.3, 0.9).normalize());
    let map = MotorMap::new(model).unwrap();
    let joints: [f64; 12] = std::array::from_fn(|i| robot::STAND_POSE[i] + 0.1 * (i as f64).sin());
    map.motors_to_q(&joints, &mut q).unwrap();
    let v = DVector::from_fn(model.nv, |i, _| (0.7 * i as f64).cos());
    let a = DVector::from_fn(model.nv, |i, _| (1.3 * i as f64).sin());
    let tau = DVector::from_fn(model.nv, |i, _| {
        if i < 6 {
            0.0
        } else {
            5.0 * (0.4 * i as f64).sin()
        }
    });
    (q, v, a, tau)
}

fn benches(c: &mut Criterion) {
    let model = Model::a1().unwrap();
    let mut data = Data::new(&model);
    let (q, v, a, tau) = state(&model);
    c.bench_function("rnea", |b| {
        b.iter(|| black_box(rnea(&model, &mut data, black_box(&q), &v, &a).unwrap()[0]))
    });
    c.bench_function("crba", |b| {
        b.iter(|| black_box(crba(&model, &mut data, black_box(&q)).unwrap()[(0, 0)]))
    });
    c.bench_function("crba+cholesky", |b| {
        b.iter(|| {
            crba(&model, &mut data, black_box(&q)).unwrap();
            cholesky(&model, &mut data).unwrap();
        })
    });
    c.bench_function("aba", |b| {
        b.iter(|| black_box(aba(&model, &mut data, black_box(&q), &v, &tau).unwrap()[0]))
    });
    c.bench_function("fk_feet", |b| {
        b.iter(|| black_box(foot_positions(&model, &mut data, black_box(&q)).unwrap()[0]))
    });
    c.bench_function("foot_kinematics", |b| {
        b.iter(|| foot_kinematics(&model, &mut data, black_box(&q), &v).unwrap())
    });
    c.bench_function("stance_dynamics_4feet", |b| {
        b.iter(|| {
            black_box(
                stance_dynamics(&model, &mut data, black_box(&q), &v, &tau, StanceSet::ALL4)
                    .unwrap()
                    .ddq[0],
            )
        })
    });
    c.bench_function("impact_map_4feet", |b| {
        b.iter(|| {
            black_box(
                impact_map(&model, &mut data, black_box(&q), &v, StanceSet::ALL4)
                    .unwrap()
                    .v_plus[0],
            )
        })
    });
    c.bench_function("rnea_derivatives", |b| {
        b.iter(|| black_box(rnea_derivatives(&model, &mut data, black_box(&q), &v, &a).unwrap().dtau_dq[(0, 0)]))
    });
    c.bench_function("aba_derivatives", |b| {
        b.iter(|| black_box(aba_derivatives(&model, &mut data, black_box(&q), &v, &tau).unwrap().ddq_dq[(0, 0)]))
    });
    let two = StanceSet::from_mask(0b1001);
    c.bench_function("stance_dynamics_derivatives_2feet", |b| {
        b.iter(|| {
            black_box(
                stance_dynamics_derivatives(&model, &mut data, black_box(&q), &v, &tau, two)
                    .unwrap()
                    .ddq_dq[(0, 0)],
            )
        })
    });
    // Touchdown of foot 1 from {0, 3}, with the velocity sign chosen so that the foot approaches.
    let vt = if hybrid::touchdown_saltation(&model, &mut data, &q, &v, &tau, two, 1).is_ok() { v.clone() } else { -&v };
    c.bench_function("saltation_touchdown", |b| {
        b.iter(|| {
            black_box(hybrid::touchdown_saltation(&model, &mut data, black_box(&q), &vt, &tau, two, 1).unwrap()[(0, 0)])
        })
    });
}

criterion_group!(dynamics_benches, benches);
criterion_main!(dynamics_benches);
