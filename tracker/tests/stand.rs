//! The stand reference's gain must stabilise four-foot stance: a base pushed sideways at 0.5 m/s
//! with bent joints returns to the stand pose under the nonlinear stance dynamics; a gain of the
//! wrong sign or in the wrong chart would diverge or drift.

use dynamics::{impact_map, Data, Model, MotorMap, StanceSet};
use nalgebra::DVector;
use tracker::chart::Chart;
use tracker::split::{q_col, v_col};
use tracker::{StandConfig, StandPlanner};

#[test]
fn stand_gain_brings_a_pushed_robot_back_under_the_nonlinear_stance_dynamics() {
    let mut sp = StandPlanner::new(&StandConfig::default()).unwrap();
    let r = sp.canonical().clone();
    // Boards get positive stiffness and damping on every joint.
    for i in 0..12 {
        assert!(-r.k[i * 36 + q_col(i)] > 1.0, "kp of motor {i}: {}", -r.k[i * 36 + q_col(i)]);
        assert!(-r.k[i * 36 + v_col(i)] > 0.0, "kd of motor {i}");
    }
    // Gravity compensation: knee torques carry the weight (non-zero), hips small.
    assert!(r.u[2].abs() > 1.0 && r.u[0].abs() < 3.0, "{:?}", r.u);
    // A lateral push of 0.5 m/s on the base while the feet stay on the ground: the plastic
    // impact map makes the velocity consistent with the stance constraints (feet do not slide).
    let model = Model::a1().unwrap();
    let mut data = Data::new(&model);
    let chart = Chart::new(&model, MotorMap::new(&model).unwrap());
    let (mut q, _) = (r.q, r.v);
    let mut qm = DVector::zeros(model.nq);
    chart.q_to_model(&q, &mut qm);
    let mut vm = DVector::zeros(model.nv);
    vm[1] = 0.5;
    let v_plus = impact_map(&model, &mut data, &qm, &vm, StanceSet::ALL4).unwrap().v_plus.clone();
    let mut v = chart.v_from_model(&v_plus);
    assert!(v[1] > 0.05, "the push moves the base: {v:?}");
    // Simulate finer than the gain's 2 ms design step: Euler's constraint drift scales with dt.
    let dt = 0.0005;
    let mut max_err: f64 = 0.0;
    for _ in 0..6000 {
        let (q1, v1) = sp.closed_loop_step(&q, &v, dt).unwrap();
        q = q1;
        v = v1;
        max_err = max_err.max((q[1] - r.q[1]).abs());
    }
    let dv: f64 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let dq: f64 = (7..19).map(|i| (q[i] - r.q[i]).powi(2)).sum::<f64>().sqrt();
    // The residual is a constant velocity of a few mm/s that semi-implicit Euler leaves in the
    // directions the stance constraints make uncontrollable (the acceleration-level constraint does
    // not correct velocity drift); the damped modes are gone after about one second.
    assert!(dv < 0.01, "velocity not damped: {dv}");
    assert!((q[1] - r.q[1]).abs() < 1e-3, "lateral offset {}", q[1] - r.q[1]);
    assert!(dq < 5e-3, "joints did not return to the stand pose: {dq}");
    assert!(max_err > 1e-3 && max_err < 0.1, "lateral excursion {max_err}");
    let _ = &mut q;
}

#[test]
fn anchoring_moves_and_turns_the_base_but_keeps_joints_torques_and_gain() {
    let sp = StandPlanner::new(&StandConfig::default()).unwrap();
    let c = sp.canonical();
    let a = sp.anchored(1.0, -2.0, 0.5);
    assert_eq!((a.q[0], a.q[1]), (1.0, -2.0));
    assert_eq!(a.q[2], c.q[2]);
    assert_eq!(&a.q[7..], &c.q[7..]);
    assert_eq!(a.u, c.u);
    assert_eq!(a.k, c.k);
    assert!((a.q[5] - 0.25f64.sin()).abs() < 1e-12 && (a.q[6] - 0.25f64.cos()).abs() < 1e-12);
}
