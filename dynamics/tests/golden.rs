//! Golden values from Pinocchio 4.1 (written by `scripts/golden.py` from our URDF, armature 0.01):
//! foot kinematics, RNEA, nonlinear effects, CRBA, ABA, stance dynamics and the impact map at
//! 20 seeded random states. Any convention slip (frame, ordering, sign) breaks these.

mod common;

use dynamics::{
    aba, crba, foot_kinematics, impact_map, nonlinear_effects, rnea, stance_dynamics, Model,
    StanceSet,
};
use nalgebra::DVector;
use serde::Deserialize;

#[derive(Deserialize)]
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
    foot_positions: Vec<f64>,
    foot_velocities: Vec<f64>,
    foot_jacobians: Vec<f64>,
    foot_drift: Vec<f64>,
    rnea: Vec<f64>,
    nle: Vec<f64>,
    mass_matrix: Vec<f64>,
    aba: Vec<f64>,
    stance_mask: u32,
    stance_ddq: Vec<f64>,
    stance_force: Vec<f64>,
    impact_v_plus: Vec<f64>,
    impact_impulse: Vec<f64>,
    com: Vec<f64>,
}

#[derive(Deserialize)]
struct Golden {
    joint_names: Vec<String>,
    total_mass: f64,
    nq: usize,
    nv: usize,
    states: Vec<State>,
}

fn golden() -> Golden {
    serde_json::from_str(include_str!("data/golden.json")).expect("golden data parses")
}

const TOL: f64 = 1e-9;

#[test]
fn model_order_and_mass_match_pinocchio() {
    let g = golden();
    let (sut, _) = common::a1();
    assert_eq!(sut.joint_names, g.joint_names);
    assert_eq!((sut.nq, sut.nv), (g.nq, g.nv));
    assert!((sut.total_mass() - g.total_mass).abs() < 1e-12);
}

#[test]
fn foot_kinematics_match_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let (q, v) = (
            DVector::from_column_slice(&s.q),
            DVector::from_column_slice(&s.v),
        );
        foot_kinematics(&model, &mut data, &q, &v).unwrap();
        let pos: Vec<f64> = data
            .feet
            .position
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        assert!(
            common::rel_err(&pos, &s.foot_positions) < TOL,
            "state {n} positions"
        );
        let vel: Vec<f64> = data
            .feet
            .velocity
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        assert!(
            common::rel_err(&vel, &s.foot_velocities) < TOL,
            "state {n} velocities"
        );
        let jac: Vec<f64> = data.feet.jacobian.transpose().iter().copied().collect();
        assert!(
            common::rel_err(&jac, &s.foot_jacobians) < TOL,
            "state {n} jacobian"
        );
        assert!(
            common::rel_err(data.feet.drift.as_slice(), &s.foot_drift) < TOL,
            "state {n} drift"
        );
    }
}

#[test]
fn rnea_and_nonlinear_effects_match_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let (q, v, a) = (
            DVector::from_column_slice(&s.q),
            DVector::from_column_slice(&s.v),
            DVector::from_column_slice(&s.a),
        );
        let tau = rnea(&model, &mut data, &q, &v, &a).unwrap();
        assert!(
            common::rel_err(tau.as_slice(), &s.rnea) < TOL,
            "state {n}: {tau} vs {:?}",
            s.rnea
        );
        let b = nonlinear_effects(&model, &mut data, &q, &v).unwrap();
        assert!(common::rel_err(b.as_slice(), &s.nle) < TOL, "state {n} nle");
    }
}

#[test]
fn crba_matches_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let q = DVector::from_column_slice(&s.q);
        let m = crba(&model, &mut data, &q).unwrap();
        let flat: Vec<f64> = m.transpose().iter().copied().collect();
        assert!(common::rel_err(&flat, &s.mass_matrix) < TOL, "state {n}");
    }
}

#[test]
fn aba_matches_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let (q, v, tau) = (
            DVector::from_column_slice(&s.q),
            DVector::from_column_slice(&s.v),
            DVector::from_column_slice(&s.tau),
        );
        let ddq = aba(&model, &mut data, &q, &v, &tau).unwrap();
        assert!(
            common::rel_err(ddq.as_slice(), &s.aba) < 1e-8,
            "state {n}: {ddq} vs {:?}",
            s.aba
        );
    }
}

#[test]
fn stance_dynamics_and_impact_map_match_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let (q, v, tau) = (
            DVector::from_column_slice(&s.q),
            DVector::from_column_slice(&s.v),
            DVector::from_column_slice(&s.tau),
        );
        let stance = StanceSet::from_mask(s.stance_mask);
        let sol = stance_dynamics(&model, &mut data, &q, &v, &tau, stance).unwrap();
        assert!(
            common::rel_err(sol.ddq.as_slice(), &s.stance_ddq) < 1e-7,
            "state {n} ddq"
        );
        assert!(
            common::rel_err(sol.force.as_slice(), &s.stance_force) < 1e-7,
            "state {n} force"
        );
        let imp = impact_map(&model, &mut data, &q, &v, stance).unwrap();
        assert!(
            common::rel_err(imp.v_plus.as_slice(), &s.impact_v_plus) < 1e-8,
            "state {n} v+"
        );
        assert!(
            common::rel_err(imp.impulse.as_slice(), &s.impact_impulse) < 1e-8,
            "state {n} impulse"
        );
    }
}

#[test]
fn centre_of_mass_matches_pinocchio() {
    let (model, mut data) = common::a1();
    for (n, s) in golden().states.iter().enumerate() {
        let (q, v) = (
            DVector::from_column_slice(&s.q),
            DVector::from_column_slice(&s.v),
        );
        let c = dynamics::centroidal(&model, &mut data, &q, &v).unwrap();
        assert!(
            common::rel_err(c.com.as_slice(), &s.com) < 1e-12,
            "state {n}"
        );
    }
    let _ = Model::a1_options();
}

#[derive(Deserialize)]
struct ArmState {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
    rnea: Vec<f64>,
    mass_matrix: Vec<f64>,
    aba: Vec<f64>,
}

#[derive(Deserialize)]
struct ArmGolden {
    joint_names: Vec<String>,
    states: Vec<ArmState>,
}

#[derive(Deserialize)]
struct WithArm {
    arm: ArmGolden,
}

#[test]
fn another_urdf_matches_pinocchio() {
    let g: WithArm = serde_json::from_str(include_str!("data/golden.json")).unwrap();
    let opts = dynamics::ModelOptions {
        feet: vec![],
        foot_radius: 0.0,
        armature: 0.0,
    };
    let model = Model::from_urdf_str(include_str!("data/arm.urdf"), &opts).unwrap();
    let mut data = dynamics::Data::new(&model);
    assert_eq!(model.joint_names, g.arm.joint_names);
    for (n, s) in g.arm.states.iter().enumerate() {
        let d = |x: &Vec<f64>| DVector::from_column_slice(x);
        let tau = rnea(&model, &mut data, &d(&s.q), &d(&s.v), &d(&s.a)).unwrap();
        assert!(
            common::rel_err(tau.as_slice(), &s.rnea) < TOL,
            "state {n} rnea"
        );
        let m: Vec<f64> = crba(&model, &mut data, &d(&s.q))
            .unwrap()
            .transpose()
            .iter()
            .copied()
            .collect();
        assert!(common::rel_err(&m, &s.mass_matrix) < TOL, "state {n} crba");
        let ddq = aba(&model, &mut data, &d(&s.q), &d(&s.v), &d(&s.tau)).unwrap();
        assert!(
            common::rel_err(ddq.as_slice(), &s.aba) < 1e-8,
            "state {n} aba"
        );
    }
}

#[derive(Deserialize)]
struct Twist {
    xi: Vec<f64>,
    rotation: Vec<f64>,
    translation: Vec<f64>,
    jexp6: Vec<f64>,
    jlog6: Vec<f64>,
}

#[derive(Deserialize)]
struct Config {
    q0: Vec<f64>,
    v: Vec<f64>,
    integrate: Vec<f64>,
    q2: Vec<f64>,
    difference: Vec<f64>,
}

#[derive(Deserialize)]
struct LieGolden {
    twists: Vec<Twist>,
    configs: Vec<Config>,
}

#[derive(Deserialize)]
struct WithLie {
    lie: LieGolden,
}

#[test]
fn se3_maps_and_configuration_integration_match_pinocchio() {
    use dynamics::lie::{exp6, jexp6, jlog6};
    use dynamics::spatial::Motion;
    use nalgebra::Vector6;
    let g: WithLie = serde_json::from_str(include_str!("data/golden.json")).unwrap();
    // The file stores matrices row-major (numpy's flatten); ours are column-major, hence the transposes.
    for (n, t) in g.lie.twists.iter().enumerate() {
        let xi = Motion::from_vector(&Vector6::from_column_slice(&t.xi));
        let m = exp6(&xi);
        let r: Vec<f64> = m.rotation.transpose().iter().copied().collect();
        assert!(
            common::rel_err(&r, &t.rotation) < 1e-14,
            "twist {n} rotation"
        );
        assert!(
            common::rel_err(m.translation.as_slice(), &t.translation) < 1e-14,
            "twist {n} translation"
        );
        let je: Vec<f64> = jexp6(&xi).transpose().iter().copied().collect();
        assert!(common::rel_err(&je, &t.jexp6) < 1e-12, "twist {n} jexp6");
        let jl: Vec<f64> = jlog6(&m).transpose().iter().copied().collect();
        assert!(common::rel_err(&jl, &t.jlog6) < 1e-10, "twist {n} jlog6");
    }
    let (model, _) = common::a1();
    for (n, c) in g.lie.configs.iter().enumerate() {
        let d = |x: &Vec<f64>| DVector::from_column_slice(x);
        let mut q1 = DVector::zeros(model.nq);
        dynamics::integrate(&model, &d(&c.q0), &d(&c.v), &mut q1).unwrap();
        // Compare rotations, not quaternions (q and −q are the same rotation).
        let (ours, theirs) = (
            dynamics::configuration::base_placement(&q1).unwrap(),
            dynamics::configuration::base_placement(&d(&c.integrate)).unwrap(),
        );
        assert!(
            (ours.rotation - theirs.rotation).amax() < 1e-12,
            "config {n} rotation"
        );
        assert!(
            (ours.translation - theirs.translation).amax() < 1e-12,
            "config {n} position"
        );
        assert!((q1.rows(7, 12) - d(&c.integrate).rows(7, 12)).amax() < 1e-12);
        let mut v = DVector::zeros(model.nv);
        dynamics::difference(&model, &d(&c.q0), &d(&c.q2), &mut v).unwrap();
        assert!(
            common::rel_err(v.as_slice(), &c.difference) < 1e-11,
            "config {n} difference"
        );
    }
}

#[derive(Deserialize)]
struct DerivState {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tau: Vec<f64>,
    rnea_dq: Vec<f64>,
    rnea_dv: Vec<f64>,
    aba_dq: Vec<f64>,
    aba_dv: Vec<f64>,
    minv: Vec<f64>,
}

#[derive(Deserialize)]
struct WithDerivatives {
    derivatives: Vec<DerivState>,
}

#[test]
fn rnea_and_aba_derivatives_match_pinocchio() {
    let g: WithDerivatives = serde_json::from_str(include_str!("data/golden.json")).unwrap();
    let (model, mut data) = common::a1();
    // Row-major in the file, column-major here.
    let flat = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> { m.transpose().iter().copied().collect() };
    assert!(!g.derivatives.is_empty());
    for (n, s) in g.derivatives.iter().enumerate() {
        let d = |x: &Vec<f64>| DVector::from_column_slice(x);
        let r = dynamics::rnea_derivatives(&model, &mut data, &d(&s.q), &d(&s.v), &d(&s.a)).unwrap();
        assert!(common::rel_err(&flat(r.dtau_dq), &s.rnea_dq) < 1e-9, "state {n} dtau/dq");
        assert!(common::rel_err(&flat(r.dtau_dv), &s.rnea_dv) < 1e-9, "state {n} dtau/dv");
        let a = dynamics::aba_derivatives(&model, &mut data, &d(&s.q), &d(&s.v), &d(&s.tau)).unwrap();
        assert!(common::rel_err(&flat(a.ddq_dq), &s.aba_dq) < 1e-8, "state {n} ddq/dq");
        assert!(common::rel_err(&flat(a.ddq_dv), &s.aba_dv) < 1e-8, "state {n} ddq/dv");
        assert!(common::rel_err(&flat(a.minv), &s.minv) < 1e-9, "state {n} minv");
    }
}
