//! Both baselines' QP solutions satisfy the friction pyramid and the normal-force bounds, in
//! cases where the cost pulls against them (so the constraints are active, not idle).

use centroidal::iqp::{InstantQp, IqpSettings};
use centroidal::mpc::{ConvexMpc, MpcSettings};
use centroidal::srbd::{Body, G_STATE, NU, NX};
use nalgebra::{Matrix3, SVector, Vector3, Vector6};

const TOL: f64 = 1e-6;

fn body() -> Body {
    Body { mass: 12.8, inertia: Matrix3::from_diagonal(&Vector3::new(0.06, 0.18, 0.2)) }
}

fn levers() -> [Vector3<f64>; 4] {
    [Vector3::new(0.18, -0.13, -0.27), Vector3::new(0.18, 0.13, -0.27), Vector3::new(-0.2, -0.13, -0.28), Vector3::new(-0.2, 0.13, -0.28)]
}

/// Largest pyramid / bound violation of one force; and how close to the pyramid it is.
fn check(f: &Vector3<f64>, mu: f64, fmin: f64, fmax: f64) -> (f64, f64) {
    let viol = [f.x.abs() - mu * f.z, f.y.abs() - mu * f.z, fmin - f.z, f.z - fmax].into_iter().fold(0.0, f64::max);
    let slack = (mu * f.z - f.x.abs()).min(mu * f.z - f.y.abs());
    (viol, slack)
}

#[test]
fn mpc_forces_stay_in_the_pyramid_and_bounds_over_the_horizon() {
    let s = MpcSettings { f_min: 5.0, f_max: 90.0, ..Default::default() };
    let mut mpc = ConvexMpc::new(body(), s);
    let mut x0 = SVector::<f64, NX>::zeros();
    x0[5] = 0.27;
    x0[G_STATE] = -9.81;
    // Asks for 1.5 m/s sideways and a big height gain at once: more than μ·f_z and f_max allow.
    let xref: Vec<_> = (0..s.horizon)
        .map(|k| {
            let mut x = x0;
            x[4] = 0.05 * (k + 1) as f64;
            x[5] = 0.35;
            x[10] = 1.5;
            x
        })
        .collect();
    let table: Vec<u8> = (0..s.horizon).map(|k| if k % 4 < 2 { 0b1001 } else { 0b0110 }).collect();
    mpc.build(&x0, &xref, &table, 0.0, &levers()).unwrap();
    mpc.solve().unwrap();
    let mut u = vec![0.0; NU * s.horizon];
    mpc.forces_over_horizon(&mut u);
    let (mut worst, mut tightest) = (0.0f64, f64::INFINITY);
    for k in 0..s.horizon {
        for i in 0..4 {
            let f = Vector3::new(u[NU * k + 3 * i], u[NU * k + 3 * i + 1], u[NU * k + 3 * i + 2]);
            if table[k] >> i & 1 == 0 {
                assert_eq!(f.norm(), 0.0, "a swing foot pushes at step {k}");
                continue;
            }
            let (v, sl) = check(&f, s.mu, s.f_min, s.f_max);
            worst = worst.max(v);
            tightest = tightest.min(sl);
        }
    }
    assert!(worst < TOL, "constraint violated by {worst}");
    // The sideways demand drives forces onto the pyramid's faces.
    assert!(tightest < 1e-3, "pyramid never active (min slack {tightest})");
    assert!(mpc.qp.max_violation(mpc.qp.x.as_slice()) < TOL);
}

#[test]
fn instant_qp_forces_stay_in_the_pyramid_and_bounds() {
    let s = IqpSettings { f_min: 10.0, f_max: 100.0, ..Default::default() };
    let mut qp = InstantQp::new(body(), s);
    let m = body().mass;
    // 6 m/s² sideways (μ g = 3.9 m/s²) and 1.6 g upward: both limits must bind.
    let b = Vector6::new(0.0, 6.0 * m, 2.6 * 9.81 * m, 0.0, 0.0, 0.0);
    for mask in [0b1111u8, 0b1001, 0b0110, 0b0111] {
        qp.build(&b, &levers(), mask).unwrap();
        let f = qp.solve().unwrap();
        let mut tightest = f64::INFINITY;
        for (i, fi) in f.iter().enumerate() {
            if mask >> i & 1 == 0 {
                assert_eq!(fi.norm(), 0.0);
                continue;
            }
            let (v, sl) = check(fi, s.mu, s.f_min, s.f_max);
            assert!(v < TOL, "mask {mask:04b} foot {i}: violated by {v} ({fi})");
            tightest = tightest.min(sl);
        }
        assert!(tightest < 1e-3, "mask {mask:04b}: pyramid never active");
    }
}
