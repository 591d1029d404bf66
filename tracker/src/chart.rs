//! The topics' state layout and tangent chart, mapped onto the `dynamics` model.
//!
//! Topics carry x = (q, v) with joints in SDK motor order; the model orders joints its own way
//! (Pinocchio's). The base part is identical in both. This module is the tracker's one place
//! that permutes, and computes x ⊖ x_ref in the chart of the gains (msgs crate docs):
//! [dynamics::difference(q_ref, q) (18), v − v_ref (18)], joints in SDK order.

use dynamics::{difference, integrate, Model, MotorMap};
use nalgebra::DVector;
use robot::{NDX, NQ, NUM_MOTORS, NV};

/// Configuration in the topics' layout.
pub type QSdk = [f64; NQ];
/// Velocity (or configuration tangent) in the topics' layout.
pub type VSdk = [f64; NV];

/// Conversions with preallocated buffers (no allocation per call).
pub struct Chart {
    map: MotorMap,
    q0: DVector<f64>,
    q1: DVector<f64>,
    dq: DVector<f64>,
}

impl Chart {
    /// Buffers for `model`.
    pub fn new(model: &Model<f64>, map: MotorMap) -> Self {
        Self { map, q0: DVector::zeros(model.nq), q1: DVector::zeros(model.nq), dq: DVector::zeros(model.nv) }
    }

    /// The motor map.
    pub fn map(&self) -> &MotorMap {
        &self.map
    }

    /// Topic-layout q → model q.
    pub fn q_to_model(&self, q: &QSdk, out: &mut DVector<f64>) {
        out.as_mut_slice()[..7].copy_from_slice(&q[..7]);
        for i in 0..NUM_MOTORS {
            out[self.map.q_index(i)] = q[7 + i];
        }
    }

    /// Model q → topic-layout q.
    pub fn q_from_model(&self, q: &DVector<f64>) -> QSdk {
        let mut out = [0.0; NQ];
        out[..7].copy_from_slice(&q.as_slice()[..7]);
        for i in 0..NUM_MOTORS {
            out[7 + i] = q[self.map.q_index(i)];
        }
        out
    }

    /// Topic-layout v (or tangent) → model order.
    pub fn v_to_model(&self, v: &VSdk, out: &mut DVector<f64>) {
        out.as_mut_slice()[..6].copy_from_slice(&v[..6]);
        for i in 0..NUM_MOTORS {
            out[self.map.v_index(i)] = v[6 + i];
        }
    }

    /// Model-order v (or tangent) → topic layout.
    pub fn v_from_model(&self, v: &DVector<f64>) -> VSdk {
        let mut out = [0.0; NV];
        out[..6].copy_from_slice(&v.as_slice()[..6]);
        for i in 0..NUM_MOTORS {
            out[6 + i] = v[self.map.v_index(i)];
        }
        out
    }

    /// q ⊖ q_ref in the topics' tangent layout.
    pub fn q_difference(&mut self, model: &Model<f64>, q_ref: &QSdk, q: &QSdk) -> VSdk {
        let mut q0 = std::mem::take(&mut self.q0);
        let mut q1 = std::mem::take(&mut self.q1);
        self.q_to_model(q_ref, &mut q0);
        self.q_to_model(q, &mut q1);
        difference(model, &q0, &q1, &mut self.dq).expect("sizes fixed at construction");
        self.q0 = q0;
        self.q1 = q1;
        self.v_from_model(&self.dq)
    }

    /// q ⊕ dq in the topics' layout.
    pub fn q_integrate(&mut self, model: &Model<f64>, q: &QSdk, dq: &VSdk) -> QSdk {
        let mut q0 = std::mem::take(&mut self.q0);
        let mut dqm = std::mem::take(&mut self.dq);
        self.q_to_model(q, &mut q0);
        self.v_to_model(dq, &mut dqm);
        integrate(model, &q0, &dqm, &mut self.q1).expect("sizes fixed at construction");
        self.q0 = q0;
        self.dq = dqm;
        self.q_from_model(&self.q1)
    }

    /// x ⊖ x_ref: [q ⊖ q_ref, v − v_ref], the chart of the gains.
    pub fn state_difference(&mut self, model: &Model<f64>, q_ref: &QSdk, v_ref: &VSdk, q: &QSdk, v: &VSdk) -> [f64; NDX] {
        let dq = self.q_difference(model, q_ref, q);
        let mut out = [0.0; NDX];
        out[..NV].copy_from_slice(&dq);
        for i in 0..NV {
            out[NV + i] = v[i] - v_ref[i];
        }
        out
    }

    /// The state a fraction `s` ∈ [0, 1] of the way from (q0, v0) to (q1, v1), on the manifold.
    pub fn interpolate(&mut self, model: &Model<f64>, q0: &QSdk, v0: &VSdk, q1: &QSdk, v1: &VSdk, s: f64) -> (QSdk, VSdk) {
        let d = self.q_difference(model, q0, q1);
        let step: VSdk = std::array::from_fn(|i| s * d[i]);
        let q = self.q_integrate(model, q0, &step);
        let v = std::array::from_fn(|i| v0[i] + s * (v1[i] - v0[i]));
        (q, v)
    }
}
