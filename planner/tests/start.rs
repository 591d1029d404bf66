//! A plan starts from a state consistent with its stance set: an estimate's errors (a few mrad
//! of tilt, joint-rate noise) must not start the rollouts with contact events in knot 0, whose
//! near-grazing saltation matrices left knot 0 with destabilising gains (the main job's stand,
//! 2026-12-21: |K| up to 3·10⁴ with positive position feedback, the robot dropped 2 cm in 10 ms).

use dynamics::{foot_heights, foot_velocities, Data, StanceSet};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use planner::{MpcSettings, ProblemSettings, Mpc, StartProjector, A1};
use robot::{NQ, NV};
use std::sync::Arc;

/// The stand as an estimator with IMU and encoder noise might report it.
fn noisy_stand(a1: &A1, tilt: [f64; 2]) -> dynamics::chart::State {
    let mut x = planner::Stand::new(a1, &robot::STAND_POSE).unwrap().x;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[3], x[4], x[5]));
    let q = UnitQuaternion::from_scaled_axis(Vector3::new(tilt[0], tilt[1], 0.0)) * q;
    (x[3], x[4], x[5], x[6]) = (q.i, q.j, q.k, q.w);
    for j in 0..12 {
        x[NQ + 6 + j] = if j % 2 == 0 { 0.05 } else { -0.04 } * (1.0 + j as f64 * 0.1);
    }
    x
}

fn feet(a1: &A1, x: &dynamics::chart::State) -> ([f64; 4], [f64; 4]) {
    let m = a1.model();
    let mut d = Data::new(m);
    let q = nalgebra::DVector::from_column_slice(&x.as_slice()[..NQ]);
    let v = nalgebra::DVector::from_column_slice(&x.as_slice()[NQ..NQ + NV]);
    let mut h = [0.0; 4];
    foot_heights(m, &mut d, &q, &mut h).unwrap();
    let s = foot_velocities(m, &mut d, &q, &v).unwrap();
    (h, std::array::from_fn(|i| s[i].norm()))
}

#[test]
fn settling_puts_the_stance_feet_on_the_ground_and_at_rest() {
    let a1 = A1::a1().unwrap();
    let x = noisy_stand(&a1, [0.002, 0.003]);
    let (h, s) = feet(&a1, &x);
    assert!(h.iter().any(|h| h.abs() > 4e-4) && s.iter().any(|s| *s > 5e-3), "the test state must be off: heights {h:?}, speeds {s:?}");
    let mut p = StartProjector::new(&a1);
    let (y, settled) = p.settle(&x, StanceSet::ALL4).unwrap();
    assert!(!settled.kept, "{settled:?}");
    let (h, s) = feet(&a1, &y);
    assert!(h.iter().all(|h| h.abs() < 1e-5), "stance feet on the ground: {h:?}");
    assert!(s.iter().all(|s| *s < 1e-9), "stance feet at rest: {s:?}");
    // Two stance feet: only they are settled; the swing feet keep their motion.
    let (y, _) = p.settle(&x, StanceSet::from_mask(0b1001)).unwrap();
    let (h, s) = feet(&a1, &y);
    assert!(h[0].abs() < 1e-5 && h[3].abs() < 1e-5 && s[0] < 1e-9 && s[3] < 1e-9, "{h:?} {s:?}");
    assert!(s[1] > 1e-3 && s[2] > 1e-3, "swing feet untouched: {s:?}");
    // A state that disagrees with its mode by more than an estimate's error is kept.
    let far = noisy_stand(&a1, [0.2, 0.0]);
    let (y, settled) = p.settle(&far, StanceSet::ALL4).unwrap();
    assert!(settled.kept && y == far, "{settled:?}");
}

#[test]
fn a_plan_from_a_noisy_stand_has_no_events_in_its_first_knot_and_stabilising_gains_there() {
    let a1 = A1::a1().unwrap();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let problem = ProblemSettings { horizon: 20, max_iterations: 2, ..ProblemSettings::default() };
    let mut mpc = Mpc::new(&a1, MpcSettings { problem, budget: None, settle_start: true, lead_knots: 0 }, Some(pool)).unwrap();
    let x = noisy_stand(&a1, [0.002, 0.003]);
    mpc.solve(1.0, &x, StanceSet::ALL4).unwrap();
    let solver = &mpc.problem.solver;
    let first: Vec<_> = solver.trajectory().all_events().filter(|(k, _)| *k == 0).map(|(_, e)| *e).collect();
    assert!(first.is_empty(), "events in knot 0: {first:?}");
    let k0 = &solver.gains().K[solver.tracking_gain_knot(0)];
    let kmax = k0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // The stand's own gains peak near 120 (measured); 10⁴ was the symptom.
    assert!(kmax < 1000.0, "|K_0| max {kmax}");
    for j in 0..12 {
        assert!(k0[(j, 6 + j)] < 0.0, "joint {j}: position feedback {} must stiffen, not soften", k0[(j, 6 + j)]);
    }
}
