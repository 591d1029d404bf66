//! The state chart, fixed-size: x = (q, v) ∈ (SE(3) × ℝ¹²) × ℝ¹⁸ with tangent
//! δx = (δq, δv) ∈ ℝ³⁶, and the one permutation between the model's joint order and the
//! topics' SDK order.
//!
//! Planner, tracker and simulator all use these functions, so x ⊕ δx, x₁ ⊖ x₀ and the gain
//! chart exist once. They wrap the same slice kernels as [`crate::integrate`] and
//! [`crate::difference`] (bit-identical results) but take and return `SVector`s: nothing
//! allocates, which the solver's knot loop needs.
//!
//! Layouts:
//! - **model state** ([`State`]): q = [p, quaternion (x, y, z, w), 12 joints in model order],
//!   v = [base linear, base angular (base frame), 12 joint rates in model order];
//! - **SDK state** ([`QSdk`], [`VSdk`]): the same with joints in SDK motor order (the topics);
//! - **gain chart**: δx = [q ⊖ q_ref (18), v − v_ref (18)], in either joint order; a gain K is
//!   12 × 36 with its rows in the input's joint order.

use crate::configuration::{difference_slices, integrate_slices};
use crate::error::DynamicsError;
use crate::lie::{exp6, jexp6};
use crate::model::MotorMap;
use crate::spatial::Motion;
use nalgebra::{SMatrix, SVector, Vector3};
use robot::{NDX, NQ, NUM_MOTORS, NV, NX};

/// A model state (q 19 | v 18), joints in model order.
pub type State = SVector<f64, NX>;
/// A state tangent vector (δq 18 | δv 18), joints in model order.
pub type StateTangent = SVector<f64, NDX>;
/// A square matrix on the state tangent space.
pub type StateMatrix = SMatrix<f64, NDX, NDX>;
/// A configuration in the topics' layout (joints in SDK order).
pub type QSdk = [f64; NQ];
/// A velocity (or configuration tangent) in the topics' layout.
pub type VSdk = [f64; NV];
/// A state tangent in the topics' layout.
pub type TangentSdk = [f64; NDX];

/// x ⊕ δx: the base moves by `world_M_base · exp6(δq_base)`, joints and velocities add.
pub fn integrate_state(x: &State, dx: &StateTangent) -> Result<State, DynamicsError> {
    let mut out = State::zeros();
    integrate_slices(&x.as_slice()[..NQ], &dx.as_slice()[..NV], &mut out.as_mut_slice()[..NQ])?;
    for i in 0..NV {
        out[NQ + i] = x[NQ + i] + dx[NV + i];
    }
    Ok(out)
}

/// x₁ ⊖ x₀ = [q₁ ⊖ q₀, v₁ − v₀], so that `integrate_state(x0, difference_state(x0, x1)) = x1`.
pub fn difference_state(x0: &State, x1: &State) -> Result<StateTangent, DynamicsError> {
    let mut out = StateTangent::zeros();
    difference_slices(&x0.as_slice()[..NQ], &x1.as_slice()[..NQ], &mut out.as_mut_slice()[..NV])?;
    for i in 0..NV {
        out[NV + i] = x1[NQ + i] - x0[NQ + i];
    }
    Ok(out)
}

/// Jacobians of `x ⊕ δx` with respect to x (tangent coordinates) and δx: identity except the
/// base blocks of the configuration part, `Ad(exp(w)⁻¹)` and `Jexp6(w)` with w = δq_base
/// (Pinocchio's `dIntegrate`).
pub fn integrate_state_jacobians(dx: &StateTangent, jx: &mut StateMatrix, jdx: &mut StateMatrix) {
    let xi = Motion::new(Vector3::new(dx[0], dx[1], dx[2]), Vector3::new(dx[3], dx[4], dx[5]));
    jx.fill_with_identity();
    jdx.fill_with_identity();
    jx.fixed_view_mut::<6, 6>(0, 0).copy_from(&exp6(&xi).inverse().motion_matrix());
    jdx.fixed_view_mut::<6, 6>(0, 0).copy_from(&jexp6(&xi));
}

/// The permutation between model joint order and SDK motor order, applied to configurations,
/// velocities, tangents, inputs and gains. Built once from a [`MotorMap`]; every method is
/// allocation-free.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SdkChart {
    /// q index (model) of SDK motor i.
    q_index: [usize; NUM_MOTORS],
    /// v index (model) of SDK motor i.
    v_index: [usize; NUM_MOTORS],
}

impl SdkChart {
    /// The chart of `map`.
    pub fn new(map: &MotorMap) -> Self {
        Self { q_index: std::array::from_fn(|i| map.q_index(i)), v_index: std::array::from_fn(|i| map.v_index(i)) }
    }

    /// Velocity index in the model of SDK motor `i` (6 + model joint).
    pub fn v_index(&self, i: usize) -> usize {
        self.v_index[i]
    }

    /// SDK-layout q → model q.
    pub fn q_to_model(&self, q: &QSdk) -> SVector<f64, NQ> {
        let mut out = SVector::<f64, NQ>::zeros();
        out.as_mut_slice()[..7].copy_from_slice(&q[..7]);
        for i in 0..NUM_MOTORS {
            out[self.q_index[i]] = q[7 + i];
        }
        out
    }

    /// Model q (any slice of length ≥ nq) → SDK layout.
    pub fn q_from_model(&self, q: &[f64]) -> QSdk {
        let mut out = [0.0; NQ];
        out[..7].copy_from_slice(&q[..7]);
        for i in 0..NUM_MOTORS {
            out[7 + i] = q[self.q_index[i]];
        }
        out
    }

    /// SDK-layout v (or configuration tangent) → model order.
    pub fn v_to_model(&self, v: &VSdk) -> SVector<f64, NV> {
        let mut out = SVector::<f64, NV>::zeros();
        out.as_mut_slice()[..6].copy_from_slice(&v[..6]);
        for i in 0..NUM_MOTORS {
            out[self.v_index[i]] = v[6 + i];
        }
        out
    }

    /// Model-order v (any slice of length ≥ nv) → SDK layout.
    pub fn v_from_model(&self, v: &[f64]) -> VSdk {
        let mut out = [0.0; NV];
        out[..6].copy_from_slice(&v[..6]);
        for i in 0..NUM_MOTORS {
            out[6 + i] = v[self.v_index[i]];
        }
        out
    }

    /// (q, v) in the SDK layout → model state.
    pub fn state_to_model(&self, q: &QSdk, v: &VSdk) -> State {
        let mut x = State::zeros();
        x.fixed_rows_mut::<NQ>(0).copy_from(&self.q_to_model(q));
        x.fixed_rows_mut::<NV>(NQ).copy_from(&self.v_to_model(v));
        x
    }

    /// Model state → (q, v) in the SDK layout.
    pub fn state_from_model(&self, x: &State) -> (QSdk, VSdk) {
        (self.q_from_model(&x.as_slice()[..NQ]), self.v_from_model(&x.as_slice()[NQ..]))
    }

    /// Model-order tangent → SDK-layout tangent (both halves permuted).
    pub fn tangent_from_model(&self, dx: &StateTangent) -> TangentSdk {
        let mut out = [0.0; NDX];
        out[..NV].copy_from_slice(&self.v_from_model(&dx.as_slice()[..NV]));
        out[NV..].copy_from_slice(&self.v_from_model(&dx.as_slice()[NV..]));
        out
    }

    /// SDK-layout tangent → model-order tangent.
    pub fn tangent_to_model(&self, dx: &TangentSdk) -> StateTangent {
        let mut out = StateTangent::zeros();
        let (a, b): (&VSdk, &VSdk) = (dx[..NV].try_into().expect("NV"), dx[NV..].try_into().expect("NV"));
        out.fixed_rows_mut::<NV>(0).copy_from(&self.v_to_model(a));
        out.fixed_rows_mut::<NV>(NV).copy_from(&self.v_to_model(b));
        out
    }

    /// Joint torques in model order (u = τ[6..18]) → SDK motor order.
    pub fn input_from_model(&self, u: &SVector<f64, NUM_MOTORS>) -> [f64; NUM_MOTORS] {
        std::array::from_fn(|i| u[self.v_index[i] - 6])
    }

    /// Joint torques in SDK motor order → model order.
    pub fn input_to_model(&self, u: &[f64; NUM_MOTORS]) -> SVector<f64, NUM_MOTORS> {
        let mut out = SVector::<f64, NUM_MOTORS>::zeros();
        for i in 0..NUM_MOTORS {
            out[self.v_index[i] - 6] = u[i];
        }
        out
    }

    /// Column of the model tangent that SDK tangent column `c` is.
    fn tangent_column(&self, c: usize) -> usize {
        let (half, j) = (c / NV, c % NV);
        half * NV + if j < 6 { j } else { self.v_index[j - 6] }
    }

    /// A gain K (12 × 36) of the model chart → row-major 12 × 36 in the SDK chart (rows by
    /// motor, columns by the SDK tangent), the layout of `Trajectory` knots.
    pub fn gain_from_model(&self, k: &SMatrix<f64, NUM_MOTORS, NDX>, out: &mut [f64; NUM_MOTORS * NDX]) {
        for i in 0..NUM_MOTORS {
            let row = self.v_index[i] - 6;
            for c in 0..NDX {
                out[i * NDX + c] = k[(row, self.tangent_column(c))];
            }
        }
    }

    /// A row-major SDK-chart gain → the model chart.
    pub fn gain_to_model(&self, k: &[f64; NUM_MOTORS * NDX]) -> SMatrix<f64, NUM_MOTORS, NDX> {
        let mut out = SMatrix::<f64, NUM_MOTORS, NDX>::zeros();
        for i in 0..NUM_MOTORS {
            let row = self.v_index[i] - 6;
            for c in 0..NDX {
                out[(row, self.tangent_column(c))] = k[i * NDX + c];
            }
        }
        out
    }

    /// q ⊖ q_ref in the SDK layout.
    pub fn q_difference(&self, q_ref: &QSdk, q: &QSdk) -> Result<VSdk, DynamicsError> {
        let (a, b) = (self.q_to_model(q_ref), self.q_to_model(q));
        let mut d = SVector::<f64, NV>::zeros();
        difference_slices(a.as_slice(), b.as_slice(), d.as_mut_slice())?;
        Ok(self.v_from_model(d.as_slice()))
    }

    /// q ⊕ dq in the SDK layout.
    pub fn q_integrate(&self, q: &QSdk, dq: &VSdk) -> Result<QSdk, DynamicsError> {
        let (a, d) = (self.q_to_model(q), self.v_to_model(dq));
        let mut out = SVector::<f64, NQ>::zeros();
        integrate_slices(a.as_slice(), d.as_slice(), out.as_mut_slice())?;
        Ok(self.q_from_model(out.as_slice()))
    }

    /// x ⊖ x_ref = [q ⊖ q_ref, v − v_ref] in the SDK layout: the chart of the gains.
    pub fn state_difference(&self, q_ref: &QSdk, v_ref: &VSdk, q: &QSdk, v: &VSdk) -> Result<TangentSdk, DynamicsError> {
        let dq = self.q_difference(q_ref, q)?;
        let mut out = [0.0; NDX];
        out[..NV].copy_from_slice(&dq);
        for i in 0..NV {
            out[NV + i] = v[i] - v_ref[i];
        }
        Ok(out)
    }

    /// The state a fraction `s` ∈ [0, 1] of the way from (q0, v0) to (q1, v1), on the manifold.
    pub fn interpolate(&self, q0: &QSdk, v0: &VSdk, q1: &QSdk, v1: &VSdk, s: f64) -> Result<(QSdk, VSdk), DynamicsError> {
        let d = self.q_difference(q0, q1)?;
        let step: VSdk = std::array::from_fn(|i| s * d[i]);
        let q = self.q_integrate(q0, &step)?;
        Ok((q, std::array::from_fn(|i| v0[i] + s * (v1[i] - v0[i]))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use nalgebra::DVector;

    fn sample_state(seed: f64) -> State {
        let mut x = State::from_fn(|i, _| ((i as f64 + 1.0) * 0.37 * seed).sin() * 0.4);
        let quat = nalgebra::Vector4::new(x[3], x[4], x[5], 1.0).normalize();
        x.fixed_rows_mut::<4>(3).copy_from(&quat);
        x
    }

    #[test]
    fn fixed_size_chart_equals_the_dynamic_one_bit_for_bit() {
        let model = Model::a1().unwrap();
        let (x0, x1) = (sample_state(1.0), sample_state(2.3));
        let d = difference_state(&x0, &x1).unwrap();
        let (q0, q1) = (DVector::from_column_slice(&x0.as_slice()[..NQ]), DVector::from_column_slice(&x1.as_slice()[..NQ]));
        let mut dd = DVector::zeros(NV);
        crate::difference(&model, &q0, &q1, &mut dd).unwrap();
        assert_eq!(&d.as_slice()[..NV], dd.as_slice());
        let back = integrate_state(&x0, &d).unwrap();
        assert!((back - x1).amax() < 1e-12);
    }

    #[test]
    fn integrate_jacobians_match_finite_differences() {
        let x = sample_state(0.7);
        let dx = StateTangent::from_fn(|i, _| ((i as f64) * 0.61).cos() * 0.3);
        let (mut jx, mut jdx) = (StateMatrix::zeros(), StateMatrix::zeros());
        integrate_state_jacobians(&dx, &mut jx, &mut jdx);
        let x1 = integrate_state(&x, &dx).unwrap();
        let h = 1e-6;
        for c in 0..NDX {
            let mut e = StateTangent::zeros();
            e[c] = h;
            let p = difference_state(&x1, &integrate_state(&integrate_state(&x, &e).unwrap(), &dx).unwrap()).unwrap();
            let m = difference_state(&x1, &integrate_state(&integrate_state(&x, &(-e)).unwrap(), &dx).unwrap()).unwrap();
            assert!(((p - m) / (2.0 * h) - jx.column(c)).amax() < 1e-6, "∂/∂x column {c}");
            let p = difference_state(&x1, &integrate_state(&x, &(dx + e)).unwrap()).unwrap();
            let m = difference_state(&x1, &integrate_state(&x, &(dx - e)).unwrap()).unwrap();
            assert!(((p - m) / (2.0 * h) - jdx.column(c)).amax() < 1e-6, "∂/∂δx column {c}");
        }
    }

    #[test]
    fn sdk_permutations_invert_and_match_the_motor_map() {
        let model = Model::a1().unwrap();
        let map = MotorMap::new(&model).unwrap();
        let chart = SdkChart::new(&map);
        let x = sample_state(1.9);
        let (q, v) = chart.state_from_model(&x);
        assert_eq!(chart.state_to_model(&q, &v), x);
        for i in 0..NUM_MOTORS {
            assert_eq!(q[7 + i], x[map.q_index(i)]);
            assert_eq!(v[6 + i], x[NQ + map.v_index(i)]);
        }
        let dx = StateTangent::from_fn(|i, _| i as f64);
        assert_eq!(chart.tangent_to_model(&chart.tangent_from_model(&dx)), dx);
        let k = SMatrix::<f64, NUM_MOTORS, NDX>::from_fn(|r, c| (r * 100 + c) as f64);
        let mut ks = [0.0; NUM_MOTORS * NDX];
        chart.gain_from_model(&k, &mut ks);
        assert_eq!(chart.gain_to_model(&ks), k);
        // The law is chart-independent: K·δx in the model equals the SDK gain times the SDK δx.
        let u_model = k * dx;
        let dxs = chart.tangent_from_model(&dx);
        let u_sdk: [f64; NUM_MOTORS] = std::array::from_fn(|i| (0..NDX).map(|c| ks[i * NDX + c] * dxs[c]).sum());
        assert_eq!(chart.input_from_model(&u_model), u_sdk);
    }
}
