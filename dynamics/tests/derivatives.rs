//! Analytical RNEA and ABA derivatives (Carpentier & Mansard) against exact forward-mode
//! derivatives: the same algorithms run on num-dual's `Dual64`, with q perturbed through
//! `integrate` (the tangent space), v and τ directly. A wrong sign, frame or missing term in any
//! entry makes the column differ; identities (`∂τ/∂a = M`, `∂q̈/∂τ = M⁻¹`, `∂q̈/∂x = −M⁻¹ ∂τ/∂x`)
//! tie the two calls together.

mod common;

use dynamics::{
    aba, aba_derivatives, crba, integrate, nonlinear_effects, rnea, rnea_derivatives, Data, Model,
};
use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

/// Column j of the derivative of `f` at q ⊕ ε e_j (kind 0), v + ε e_j (kind 1) or the third
/// argument + ε e_j (kind 2), evaluated with dual numbers.
fn dual_jacobian(
    model: &Model,
    q: &DVector<f64>,
    v: &DVector<f64>,
    w: &DVector<f64>,
    kind: usize,
    mut f: impl FnMut(&Model<Dual64>, &mut Data<Dual64>, &DVector<Dual64>, &DVector<Dual64>, &DVector<Dual64>) -> DVector<Dual64>,
) -> DMatrix<f64> {
    let dmodel: Model<Dual64> = model.cast();
    let mut ddata = Data::new(&dmodel);
    let nv = model.nv;
    let mut out = DMatrix::zeros(nv, nv);
    let dq0 = q.map(Dual64::from_re);
    for j in 0..nv {
        let e = |x: &DVector<f64>, on: bool| {
            DVector::from_fn(nv, |i, _| Dual64::new(x[i], if on && i == j { 1.0 } else { 0.0 }))
        };
        let mut dq = dq0.clone();
        if kind == 0 {
            let dir = DVector::from_fn(nv, |i, _| Dual64::new(0.0, if i == j { 1.0 } else { 0.0 }));
            integrate(&dmodel, &dq0, &dir, &mut dq).unwrap();
        }
        let r = f(&dmodel, &mut ddata, &dq, &e(v, kind == 1), &e(w, kind == 2));
        for i in 0..nv {
            out[(i, j)] = r[i].eps;
        }
    }
    out
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

#[test]
fn rnea_derivatives_equal_dual_number_derivatives() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(61);
    for n in 0..6 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let a = common::random_v(&model, &mut rng, 3.0);
        let d = rnea_derivatives(&model, &mut data, &q, &v, &a).unwrap();
        let (tau, dq, dv, da) = (d.tau.clone(), d.dtau_dq.clone(), d.dtau_dv.clone(), d.dtau_da.clone());
        let r = |m: &Model<Dual64>, d: &mut Data<Dual64>, q: &DVector<Dual64>, v: &DVector<Dual64>, a: &DVector<Dual64>| {
            rnea(m, d, q, v, a).unwrap().clone()
        };
        let want_q = dual_jacobian(&model, &q, &v, &a, 0, r);
        let want_v = dual_jacobian(&model, &q, &v, &a, 1, r);
        assert!(rel(&dq, &want_q) < 1e-9, "state {n} dtau/dq: {}", rel(&dq, &want_q));
        assert!(rel(&dv, &want_v) < 1e-9, "state {n} dtau/dv: {}", rel(&dv, &want_v));
        let m = crba(&model, &mut data, &q).unwrap();
        assert!(rel(&da, m) < 1e-12, "state {n} dtau/da = M");
        let t = rnea(&model, &mut data, &q, &v, &a).unwrap();
        assert!((&tau - t).amax() < 1e-9 * t.amax().max(1.0), "state {n} tau");
    }
}

#[test]
fn aba_derivatives_equal_dual_number_derivatives() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(62);
    for n in 0..6 {
        let q = common::random_q(&model, &mut rng);
        let v = common::random_v(&model, &mut rng, 2.0);
        let tau = common::random_tau(&model, &mut rng);
        let d = aba_derivatives(&model, &mut data, &q, &v, &tau).unwrap();
        let (ddq, dq, dv, minv) = (d.ddq.clone(), d.ddq_dq.clone(), d.ddq_dv.clone(), d.minv.clone());
        // The documented side results: M, b and τ = RNEA(q, v, q̈) = the input τ.
        let (m_left, b_left) = (data.crba.mass_matrix.clone(), data.rnea.nle.clone());
        assert!((&data.derivatives.tau - &tau).amax() < 1e-9 * tau.amax().max(1.0), "state {n} tau");
        let b = nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
        assert!((&b_left - &b).amax() < 1e-9 * b.amax().max(1.0), "state {n} nle");
        let m = crba(&model, &mut data, &q).unwrap().clone();
        assert!((&m_left - &m).amax() < 1e-9 * m.amax(), "state {n} mass matrix");
        assert!(minv == minv.transpose(), "state {n} M⁻¹ exactly symmetric");
        let f = |m: &Model<Dual64>, d: &mut Data<Dual64>, q: &DVector<Dual64>, v: &DVector<Dual64>, t: &DVector<Dual64>| {
            aba(m, d, q, v, t).unwrap().clone()
        };
        let want_q = dual_jacobian(&model, &q, &v, &tau, 0, f);
        let want_v = dual_jacobian(&model, &q, &v, &tau, 1, f);
        let want_t = dual_jacobian(&model, &q, &v, &tau, 2, f);
        assert!(rel(&dq, &want_q) < 1e-8, "state {n} ddq/dq: {}", rel(&dq, &want_q));
        assert!(rel(&dv, &want_v) < 1e-8, "state {n} ddq/dv: {}", rel(&dv, &want_v));
        assert!(rel(&minv, &want_t) < 1e-8, "state {n} ddq/dtau: {}", rel(&minv, &want_t));
        let a = aba(&model, &mut data, &q, &v, &tau).unwrap();
        assert!((&ddq - a).amax() < 1e-8 * a.amax().max(1.0), "state {n} ddq");
        // M⁻¹ is the inverse of CRBA's M.
        let m = crba(&model, &mut data, &q).unwrap();
        assert!((m * &minv - DMatrix::identity(model.nv, model.nv)).amax() < 1e-9);
    }
}
