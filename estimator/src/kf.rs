//! The linear Kalman filter of MIT Cheetah-Software (`LinearKFPositionVelocityEstimator`,
//! a1.md C.2), with per-leg trust from a contact probability instead of a gait phase.
//!
//! State (18, world frame): x = [p (base), v (base), f₁..f₄ (foot contact points)].
//! Process: p ← p + dt·v, v ← v + dt·a with a = R·f_imu + g; feet constant.
//! Measurements (28), from leg kinematics and the IMU:
//! - rows 3i..3i+3: p − fᵢ = −(R·rᵢ) + ρ·ẑ (rᵢ: foot-sphere centre in the base frame, ρ: radius);
//! - rows 12+3i..: v = −R·(ω × rᵢ + ṙᵢ) for a stance foot, blended with v̂ by trust;
//! - row 24+i: fᵢ_z = ground height for a stance foot (flat ground), v̂-consistent for swing.
//!
//! Untrusted legs get their foot process noise, velocity and height noise multiplied by
//! (1 + (1 − trust)·gain). The measurement matrix C is sparse (±1 entries); the update exploits
//! it, so one step costs a 28×28 Cholesky and two small products (no allocation).

use nalgebra::{Cholesky, SMatrix, SVector, Vector3};
use robot::NUM_LEGS;

use crate::config::KfConfig;

/// State dimension.
pub const NS: usize = 18;
/// Measurement dimension.
pub const NM: usize = 28;

type Mat18 = SMatrix<f64, NS, NS>;

/// What leg kinematics and the IMU say at one instant (all world-aligned).
#[derive(Debug, Clone, Copy)]
pub struct LegMeasurement {
    /// R·rᵢ: foot-sphere centre relative to the base origin, world axes, m.
    pub foot_offset_world: [Vector3<f64>; NUM_LEGS],
    /// −R·(ω × rᵢ + ṙᵢ): base velocity implied by a stationary foot i, world, m/s.
    pub base_velocity_from_leg: [Vector3<f64>; NUM_LEGS],
    /// Trust in each leg's contact, [0, 1].
    pub trust: [f64; NUM_LEGS],
}

/// The filter.
#[derive(Debug, Clone)]
pub struct LinearKf {
    cfg: KfConfig,
    x: SVector<f64, NS>,
    p: Mat18,
    foot_radius: f64,
}

/// One row of the sparse C: +1 at `plus`, −1 at `minus` (if any).
#[derive(Clone, Copy)]
struct Row {
    plus: usize,
    minus: Option<usize>,
}

fn row(r: usize) -> Row {
    match r {
        0..=11 => Row { plus: r % 3, minus: Some(6 + r) },
        12..=23 => Row { plus: 3 + (r - 12) % 3, minus: None },
        _ => Row { plus: 6 + 3 * (r - 24) + 2, minus: None },
    }
}

impl LinearKf {
    /// A filter with the initial covariance of `cfg`, state zero.
    pub fn new(cfg: KfConfig, foot_radius: f64) -> Self {
        let p = Mat18::identity() * cfg.initial_covariance;
        Self { cfg, x: SVector::zeros(), p, foot_radius }
    }

    /// Place the base at `p` at rest with the feet where the kinematics put them.
    pub fn reset(&mut self, p: Vector3<f64>, foot_offset_world: &[Vector3<f64>; NUM_LEGS]) {
        self.x.fill(0.0);
        self.x.fixed_rows_mut::<3>(0).copy_from(&p);
        for (i, off) in foot_offset_world.iter().enumerate() {
            let f = p + off - Vector3::z() * self.foot_radius;
            self.x.fixed_rows_mut::<3>(6 + 3 * i).copy_from(&f);
        }
        self.p = Mat18::identity() * self.cfg.initial_covariance;
    }

    fn untrust(&self, trust: f64) -> f64 {
        1.0 + (1.0 - trust.clamp(0.0, 1.0)) * self.cfg.untrusted_noise_gain
    }

    /// Propagate by `dt` with world acceleration `a` (gravity included).
    pub fn predict(&mut self, dt: f64, a: &Vector3<f64>, trust: &[f64; NUM_LEGS]) {
        // x ← A x + B a
        for k in 0..3 {
            self.x[k] += dt * self.x[3 + k];
            self.x[3 + k] += dt * a[k];
        }
        // P ← A P Aᵀ with A = I + dt·E (E: p-rows pick v): rows and columns 0..3 gain dt·(3..6).
        for c in 0..NS {
            for k in 0..3 {
                self.p[(k, c)] += dt * self.p[(3 + k, c)];
            }
        }
        for r in 0..NS {
            for k in 0..3 {
                self.p[(r, k)] += dt * self.p[(r, 3 + k)];
            }
        }
        let c = &self.cfg;
        for k in 0..3 {
            self.p[(k, k)] += dt / 20.0 * c.imu_process_noise_position;
            self.p[(3 + k, 3 + k)] += dt * robot::GRAVITY / 20.0 * c.imu_process_noise_velocity;
        }
        for (leg, &t) in trust.iter().enumerate() {
            let q = dt * c.foot_process_noise_position * self.untrust(t);
            for k in 0..3 {
                let i = 6 + 3 * leg + k;
                self.p[(i, i)] += q;
            }
        }
    }

    /// Correct with one set of leg measurements. Returns false (state unchanged) if the
    /// innovation covariance is not positive definite.
    pub fn update(&mut self, m: &LegMeasurement) -> bool {
        let c = &self.cfg;
        let mut y = SVector::<f64, NM>::zeros();
        let mut rdiag = SVector::<f64, NM>::zeros();
        let v_hat = self.x.fixed_rows::<3>(3).into_owned();
        for leg in 0..NUM_LEGS {
            let t = m.trust[leg].clamp(0.0, 1.0);
            let u = self.untrust(t);
            for k in 0..3 {
                y[3 * leg + k] = -m.foot_offset_world[leg][k] + if k == 2 { self.foot_radius } else { 0.0 };
                rdiag[3 * leg + k] = c.foot_sensor_noise_position;
                y[12 + 3 * leg + k] = t * m.base_velocity_from_leg[leg][k] + (1.0 - t) * v_hat[k];
                rdiag[12 + 3 * leg + k] = c.foot_sensor_noise_velocity * u;
            }
            let z_pred = self.x[6 + 3 * leg + 2];
            y[24 + leg] = t * c.ground_height + (1.0 - t) * z_pred;
            rdiag[24 + leg] = c.foot_height_sensor_noise * u;
        }
        // Innovation e = y − C x, CP = C·P (rows are ± rows of P), S = CP·Cᵀ + R.
        let mut cp = SMatrix::<f64, NM, NS>::zeros();
        let mut e = y;
        for r in 0..NM {
            let rw = row(r);
            e[r] -= self.x[rw.plus] - rw.minus.map_or(0.0, |m| self.x[m]);
            for j in 0..NS {
                cp[(r, j)] = self.p[(rw.plus, j)] - rw.minus.map_or(0.0, |m| self.p[(m, j)]);
            }
        }
        let mut s = SMatrix::<f64, NM, NM>::zeros();
        for r in 0..NM {
            for col in 0..NM {
                let rw = row(col);
                s[(r, col)] = cp[(r, rw.plus)] - rw.minus.map_or(0.0, |m| cp[(r, m)]);
            }
            s[(r, r)] += rdiag[r];
        }
        let Some(chol) = Cholesky::new(s) else { return false };
        // Gain K = P Cᵀ S⁻¹ = (S⁻¹ CP)ᵀ.
        let s_inv_cp = chol.solve(&cp);
        let s_inv_e = chol.solve(&e);
        self.x += cp.transpose() * s_inv_e;
        self.p -= cp.transpose() * s_inv_cp;
        self.p = (self.p + self.p.transpose()) * 0.5;
        // Cheetah's bound on horizontal drift of the covariance.
        let det_xy = self.p[(0, 0)] * self.p[(1, 1)] - self.p[(0, 1)] * self.p[(1, 0)];
        if det_xy > 1e-6 {
            for k in 2..NS {
                for (a, b) in [(0, k), (1, k)] {
                    self.p[(a, b)] = 0.0;
                    self.p[(b, a)] = 0.0;
                }
            }
            for a in 0..2 {
                for b in 0..2 {
                    self.p[(a, b)] /= 10.0;
                }
            }
        }
        true
    }

    /// Base position, world, m.
    pub fn position(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(0).into_owned()
    }

    /// Base velocity, world, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(3).into_owned()
    }

    /// Foot contact point of leg `i`, world, m.
    pub fn foot(&self, i: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(6 + 3 * i).into_owned()
    }

    /// Covariance diagonal.
    pub fn covariance_diagonal(&self) -> [f64; NS] {
        std::array::from_fn(|i| self.p[(i, i)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing_measurement(base: Vector3<f64>, feet: &[Vector3<f64>; 4], radius: f64) -> LegMeasurement {
        LegMeasurement {
            foot_offset_world: std::array::from_fn(|i| feet[i] + Vector3::z() * radius - base),
            base_velocity_from_leg: [Vector3::zeros(); 4],
            trust: [1.0; 4],
        }
    }

    #[test]
    fn sparse_rows_match_the_dense_measurement_matrix() {
        // C: [I 0 −I_i] (12 rows), [0 I 0] (12 rows), foot z picks (4 rows).
        for r in 0..NM {
            let rw = row(r);
            match r {
                0..=11 => assert_eq!((rw.plus, rw.minus), (r % 3, Some(6 + 3 * (r / 3) + r % 3))),
                12..=23 => assert_eq!((rw.plus, rw.minus), (3 + (r - 12) % 3, None)),
                _ => assert_eq!((rw.plus, rw.minus), ([8, 11, 14, 17][r - 24], None)),
            }
        }
    }

    #[test]
    fn a_standing_robot_converges_to_its_height_from_a_wrong_start() {
        let r = 0.02;
        let feet = [Vector3::new(0.18, -0.13, 0.0), Vector3::new(0.18, 0.13, 0.0), Vector3::new(-0.18, -0.13, 0.0), Vector3::new(-0.18, 0.13, 0.0)];
        let base = Vector3::new(0.0, 0.0, 0.3);
        let mut kf = LinearKf::new(KfConfig::default(), r);
        let m = standing_measurement(base, &feet, r);
        // Start 5 cm too low with the feet where that wrong base puts them.
        kf.reset(base - Vector3::z() * 0.05, &m.foot_offset_world);
        let g = Vector3::new(0.0, 0.0, 0.0); // at rest: R f_imu + g = 0
        for _ in 0..2000 {
            kf.predict(0.001, &g, &m.trust);
            assert!(kf.update(&m));
        }
        assert!((kf.position() - base).norm() < 1e-3, "{:?}", kf.position());
        assert!(kf.velocity().norm() < 1e-6);
        for (i, f) in feet.iter().enumerate() {
            assert!((kf.foot(i) - f).norm() < 1e-3);
        }
    }

    #[test]
    fn an_untrusted_leg_does_not_pull_the_estimate() {
        let r = 0.02;
        let feet = [Vector3::new(0.18, -0.13, 0.0), Vector3::new(0.18, 0.13, 0.0), Vector3::new(-0.18, -0.13, 0.0), Vector3::new(-0.18, 0.13, 0.0)];
        let base = Vector3::new(0.0, 0.0, 0.3);
        let mut kf = LinearKf::new(KfConfig::default(), r);
        let mut m = standing_measurement(base, &feet, r);
        kf.reset(base, &m.foot_offset_world);
        // Leg 0 swings and reports a wild velocity; with trust 0 it must not move the estimate.
        m.trust[0] = 0.0;
        m.base_velocity_from_leg[0] = Vector3::new(5.0, 0.0, 0.0);
        for _ in 0..500 {
            kf.predict(0.001, &Vector3::zeros(), &m.trust);
            kf.update(&m);
        }
        assert!(kf.velocity().norm() < 1e-3, "{:?}", kf.velocity());
    }
}
