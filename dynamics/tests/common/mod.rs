//! Shared helpers for the integration tests: the A1 model and seeded random states.
#![allow(dead_code)]

use dynamics::{Data, Model};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

pub fn a1() -> (Model, Data) {
    let model = Model::a1().expect("shipped URDF loads");
    let data = Data::new(&model);
    (model, data)
}

pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

fn normal(rng: &mut StdRng) -> f64 {
    // Box-Muller; enough for test inputs.
    let u1: f64 = rng.random_range(1e-12..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// A random configuration: base anywhere within a metre, random orientation, joints within limits.
pub fn random_q(model: &Model, rng: &mut StdRng) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq);
    for i in 0..3 {
        q[i] = rng.random_range(-1.0..1.0);
    }
    let quat: Vec<f64> = (0..4).map(|_| normal(rng)).collect();
    let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    for i in 0..4 {
        q[3 + i] = quat[i] / n;
    }
    for j in 0..model.njoints() {
        let (lo, hi) = (
            model.lower_limit[j].max(-3.0),
            model.upper_limit[j].min(3.0),
        );
        q[7 + j] = rng.random_range(lo..hi);
    }
    q
}

/// A random tangent vector with standard-normal entries times `scale`.
pub fn random_v(model: &Model, rng: &mut StdRng, scale: f64) -> DVector<f64> {
    DVector::from_fn(model.nv, |_, _| normal(rng) * scale)
}

/// Random joint torques (base rows zero) within ±20 N·m.
pub fn random_tau(model: &Model, rng: &mut StdRng) -> DVector<f64> {
    DVector::from_fn(model.nv, |i, _| {
        if i < 6 {
            0.0
        } else {
            rng.random_range(-20.0..20.0)
        }
    })
}

/// Max |a − b| relative to max(1, |b|∞).
pub fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// Forward-mode Jacobian with dual numbers: column j is the derivative of `f` at q ⊕ ε e_j
/// (`wrt = 0`, the tangent space), v + ε e_j (`wrt = 1`) or w + ε e_j (`wrt = 2`); `f` returns
/// `rows` values.
pub fn dual_jacobian(
    model: &dynamics::Model,
    q: &DVector<f64>,
    v: &DVector<f64>,
    w: &DVector<f64>,
    wrt: usize,
    rows: usize,
    mut f: impl FnMut(
        &dynamics::Model<num_dual::Dual64>,
        &mut dynamics::Data<num_dual::Dual64>,
        &DVector<num_dual::Dual64>,
        &DVector<num_dual::Dual64>,
        &DVector<num_dual::Dual64>,
    ) -> DVector<num_dual::Dual64>,
) -> nalgebra::DMatrix<f64> {
    use num_dual::Dual64;
    let dmodel: dynamics::Model<Dual64> = model.cast();
    let mut ddata = dynamics::Data::new(&dmodel);
    let nv = model.nv;
    let mut out = nalgebra::DMatrix::zeros(rows, nv);
    let dq0 = q.map(Dual64::from_re);
    for j in 0..nv {
        let seed = |x: &DVector<f64>, on: bool| {
            DVector::from_fn(x.len(), |i, _| {
                Dual64::new(x[i], if on && i == j { 1.0 } else { 0.0 })
            })
        };
        let mut dq = dq0.clone();
        if wrt == 0 {
            let dir = seed(&DVector::zeros(nv), true);
            dynamics::integrate(&dmodel, &dq0, &dir, &mut dq).unwrap();
        }
        let r = f(
            &dmodel,
            &mut ddata,
            &dq,
            &seed(v, wrt == 1),
            &seed(w, wrt == 2),
        );
        for i in 0..rows {
            out[(i, j)] = r[i].eps;
        }
    }
    out
}

/// max |a − b| / max(1, |b|∞) for matrices.
pub fn rel_mat(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}
