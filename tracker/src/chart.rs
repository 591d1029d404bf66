//! The topics' state layout and tangent chart, mapped onto the `dynamics` model.
//!
//! Topics carry x = (q, v) with joints in SDK motor order; the model orders joints its own way
//! (Pinocchio's). The permutation and the chart of the gains (msgs crate docs:
//! [dynamics::difference(q_ref, q) (18), v − v_ref (18)], joints in SDK order) live once, in
//! [`dynamics::chart`]; this adapter gives the tracker's `DVector`-based code the same calls.

use dynamics::chart::SdkChart;
use dynamics::{Model, MotorMap};
use nalgebra::DVector;
use robot::NDX;

pub use dynamics::chart::{QSdk, VSdk};

/// The SDK chart plus the motor map, for the tracker's model-side buffers.
pub struct Chart {
    map: MotorMap,
    sdk: SdkChart,
}

impl Chart {
    /// The chart of `map` (`model` is accepted for symmetry with the model-side buffers).
    pub fn new(_model: &Model<f64>, map: MotorMap) -> Self {
        let sdk = SdkChart::new(&map);
        Self { map, sdk }
    }

    /// The motor map.
    pub fn map(&self) -> &MotorMap {
        &self.map
    }

    /// The fixed-size chart.
    pub fn sdk(&self) -> &SdkChart {
        &self.sdk
    }

    /// Topic-layout q → model q.
    pub fn q_to_model(&self, q: &QSdk, out: &mut DVector<f64>) {
        out.copy_from_slice(self.sdk.q_to_model(q).as_slice());
    }

    /// Model q → topic-layout q.
    pub fn q_from_model(&self, q: &DVector<f64>) -> QSdk {
        self.sdk.q_from_model(q.as_slice())
    }

    /// Topic-layout v (or tangent) → model order.
    pub fn v_to_model(&self, v: &VSdk, out: &mut DVector<f64>) {
        out.copy_from_slice(self.sdk.v_to_model(v).as_slice());
    }

    /// Model-order v (or tangent) → topic layout.
    pub fn v_from_model(&self, v: &DVector<f64>) -> VSdk {
        self.sdk.v_from_model(v.as_slice())
    }

    /// q ⊖ q_ref in the topics' tangent layout. A validated configuration has a unit quaternion,
    /// so the only error (a zero quaternion) cannot occur from topic data; were it to, the
    /// difference is non-finite (not a panic), the resulting `LowCmd` fails the bridge's
    /// validation and the bridge damps after its command timeout.
    pub fn q_difference(&mut self, _model: &Model<f64>, q_ref: &QSdk, q: &QSdk) -> VSdk {
        self.sdk.q_difference(q_ref, q).unwrap_or([f64::NAN; robot::NV])
    }

    /// q ⊕ dq in the topics' layout (non-finite on a zero quaternion, see [`Chart::q_difference`]).
    pub fn q_integrate(&mut self, _model: &Model<f64>, q: &QSdk, dq: &VSdk) -> QSdk {
        self.sdk.q_integrate(q, dq).unwrap_or([f64::NAN; robot::NQ])
    }

    /// x ⊖ x_ref: [q ⊖ q_ref, v − v_ref], the chart of the gains.
    pub fn state_difference(&mut self, _model: &Model<f64>, q_ref: &QSdk, v_ref: &VSdk, q: &QSdk, v: &VSdk) -> [f64; NDX] {
        self.sdk.state_difference(q_ref, v_ref, q, v).unwrap_or([f64::NAN; NDX])
    }

    /// The state a fraction `s` ∈ [0, 1] of the way from (q0, v0) to (q1, v1), on the manifold.
    pub fn interpolate(&mut self, _model: &Model<f64>, q0: &QSdk, v0: &VSdk, q1: &QSdk, v1: &VSdk, s: f64) -> (QSdk, VSdk) {
        self.sdk.interpolate(q0, v0, q1, v1, s).unwrap_or(([f64::NAN; robot::NQ], [f64::NAN; robot::NV]))
    }
}
