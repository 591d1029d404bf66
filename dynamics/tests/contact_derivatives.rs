//! Stance-dynamics and impact-map derivatives against exact dual-number derivatives of
//! `stance_dynamics` / `impact_map` (which solve the KKT systems independently), over random
//! states and every stance set; plus central finite differences in the tangent space for a few
//! states, so that the test does not rest on the dual-number path alone.

mod common;

use dynamics::{
    impact_map, impact_map_derivatives, integrate, stance_dynamics, stance_dynamics_derivatives,
    StanceSet,
};
use nalgebra::{DMatrix, DVector};

fn stacked(a: &DVector<num_dual::Dual64>, b: &DVector<num_dual::Dual64>) -> DVector<num_dual::Dual64> {
    DVector::from_iterator(a.len() + b.len(), a.iter().chain(b.iter()).copied())
}

#[test]
fn stance_derivatives_equal_dual_number_derivatives_for_every_stance_set() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(71);
    let nv = model.nv;
    for mask in 0..16u32 {
        let stance = StanceSet::from_mask(mask);
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 1.5);
        let tau = common::random_tau(&model, &mut rng);
        let d = stance_dynamics_derivatives(&model, &mut data, &q, &v, &tau, stance).unwrap();
        let got: Vec<DMatrix<f64>> = [
            (d.ddq_dq, d.force_dq),
            (d.ddq_dv, d.force_dv),
            (d.ddq_dtau, d.force_dtau),
        ]
        .iter()
        .map(|(a, b)| {
            let mut m = DMatrix::zeros(nv + 12, nv);
            m.rows_mut(0, nv).copy_from(*a);
            m.rows_mut(nv, 12).copy_from(*b);
            m
        })
        .collect();
        for (wrt, g) in got.iter().enumerate() {
            let want = common::dual_jacobian(&model, &q, &v, &tau, wrt, nv + 12, |m, d, q, v, t| {
                let s = stance_dynamics(m, d, q, v, t, stance).unwrap();
                stacked(s.ddq, s.force)
            });
            let e = common::rel_mat(g, &want);
            assert!(e < 1e-7, "stance {mask:#06b} wrt {wrt}: {e}");
        }
    }
}

#[test]
fn impact_derivatives_equal_dual_number_derivatives_for_every_stance_set() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(72);
    let nv = model.nv;
    for mask in 1..16u32 {
        let stance = StanceSet::from_mask(mask);
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 1.5);
        let d = impact_map_derivatives(&model, &mut data, &q, &v, stance).unwrap();
        for (wrt, (a, b)) in [(d.v_plus_dq, d.impulse_dq), (d.v_plus_dv, d.impulse_dv)].iter().enumerate() {
            let mut g = DMatrix::zeros(nv + 12, nv);
            g.rows_mut(0, nv).copy_from(*a);
            g.rows_mut(nv, 12).copy_from(*b);
            let want = common::dual_jacobian(&model, &q, &v, &v, wrt, nv + 12, |m, d, q, v, _| {
                let s = impact_map(m, d, q, v, stance).unwrap();
                stacked(s.v_plus, s.impulse)
            });
            let e = common::rel_mat(&g, &want);
            assert!(e < 1e-7, "stance {mask:#06b} wrt {wrt}: {e}");
        }
    }
}

#[test]
fn stance_derivatives_match_central_finite_differences_in_the_tangent_space() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(73);
    let nv = model.nv;
    let h = 1e-6;
    for &mask in &[0b1111u32, 0b1001, 0b0100] {
        let stance = StanceSet::from_mask(mask);
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 1.0);
        let tau = common::random_tau(&model, &mut rng);
        let d = stance_dynamics_derivatives(&model, &mut data, &q, &v, &tau, stance).unwrap();
        let (aq, av) = (d.ddq_dq.clone(), d.ddq_dv.clone());
        let mut fd_q = DMatrix::zeros(nv, nv);
        let mut fd_v = DMatrix::zeros(nv, nv);
        let mut qp = q.clone();
        for j in 0..nv {
            let mut e = DVector::zeros(nv);
            let mut col = |sign: f64, data: &mut dynamics::Data| {
                e[j] = sign * h;
                integrate(&model, &q, &e, &mut qp).unwrap();
                let a = stance_dynamics(&model, data, &qp, &v, &tau, stance).unwrap().ddq.clone();
                let b = stance_dynamics(&model, data, &q, &(&v + &e), &tau, stance).unwrap().ddq.clone();
                (a, b)
            };
            let (ap, bp) = col(1.0, &mut data);
            let (am, bm) = col(-1.0, &mut data);
            fd_q.set_column(j, &((ap - am) / (2.0 * h)));
            fd_v.set_column(j, &((bp - bm) / (2.0 * h)));
        }
        let (eq, ev) = (common::rel_mat(&aq, &fd_q), common::rel_mat(&av, &fd_v));
        assert!(eq < 1e-6 && ev < 1e-6, "stance {mask:#06b}: dq {eq}, dv {ev}");
    }
}
