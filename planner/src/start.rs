//! The state a plan starts from, made consistent with the mode it starts in.
//!
//! An estimate's stance feet touch the ground only up to the estimate's errors: a 3 mrad error
//! in pitch (IMU noise) puts one pair of feet 0.6 mm into the ground and the other 0.6 mm above
//! it, and joint-rate noise gives stance feet a velocity. Rolled out in the simulator, such a
//! state lifts the floating feet off at the first substep and lands them again a few
//! milliseconds later: three spurious events inside knot 0, whose saltation matrices map the
//! value function through near-grazing transitions and leave knot 0 with gains of 10⁴ and
//! positive position feedback (measured on the main job's stand, 2026-12-21: the robot dropped
//! 2 cm in 10 ms, twice, before any push).
//!
//! [`StartProjector::settle`] removes that inconsistency before a solve: the base is moved by the
//! least-squares height and roll/pitch correction that puts the stance feet on the ground
//! (z = 0), and the velocity is projected onto the stance constraint by the plastic impact map of
//! the mode (stance feet at rest). Corrections larger than an estimate's error
//! ([`StartProjector::MAX_HEIGHT_M`], [`StartProjector::MAX_TILT_RAD`]) mean the mode and the
//! state disagree; the state is then kept as it is.

use crate::system::{A1Data, Torques, A1};
use dynamics::chart::State;
use dynamics::{foot_heights, impact_map, DynamicsError, StanceSet};
use hilqr::HybridSystem;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use robot::{NQ, NUM_LEGS, NV};

/// What [`StartProjector::settle`] changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Settled {
    /// Base height change, m.
    pub height_m: f64,
    /// Base rotation about world x and y, rad.
    pub tilt_rad: [f64; 2],
    /// Largest stance-foot speed removed, m/s.
    pub foot_speed_mps: f64,
    /// The correction was too large to be an estimate's error: the state was kept.
    pub kept: bool,
}

/// Makes start states consistent with their stance set (scratch owned, nothing allocated per
/// call).
pub struct StartProjector {
    a1: A1,
    data: A1Data,
    heights: [f64; NUM_LEGS],
}

impl StartProjector {
    /// The largest height correction taken as an estimate's error, m.
    pub const MAX_HEIGHT_M: f64 = 0.01;
    /// The largest roll/pitch correction taken as an estimate's error, rad.
    pub const MAX_TILT_RAD: f64 = 0.05;

    /// A projector for `a1`.
    pub fn new(a1: &A1) -> Self {
        Self { a1: a1.clone(), data: a1.create_data(), heights: [0.0; NUM_LEGS] }
    }

    /// `x` with the stance feet of `mode` on the ground and at rest (model layout).
    pub fn settle(&mut self, x: &State, mode: StanceSet) -> Result<(State, Settled), DynamicsError> {
        if mode.is_empty() {
            return Ok((*x, Settled::default()));
        }
        let model = self.a1.model();
        let mut out = *x;
        self.data.load(x, &Torques::zeros());
        let (q, _, _, d, _) = self.data.parts_with_scratch();
        foot_heights(model, d, q, &mut self.heights)?;
        let base = Vector3::new(x[0], x[1], x[2]);
        // Least squares over the stance feet for δ = (δz, δθx, δθy): foot i's height changes by
        // δz + δθx·(y_i − p_y) − δθy·(x_i − p_x) under a small world rotation about the base
        // origin. A small damping on the angles keeps one- and two-foot stances solvable (their
        // free directions stay zero).
        let mut normal = Matrix3::from_diagonal(&Vector3::new(0.0, 1e-6, 1e-6));
        let mut rhs = Vector3::zeros();
        for (i, h) in self.heights.iter().enumerate() {
            if !mode.contains(i) {
                continue;
            }
            let r = d.feet.position[i] - base;
            let a = Vector3::new(1.0, r.y, -r.x);
            normal += a * a.transpose();
            rhs -= a * *h;
        }
        let Some(delta) = normal.cholesky().map(|c| c.solve(&rhs)) else {
            return Ok((*x, Settled { kept: true, ..Settled::default() }));
        };
        if delta[0].abs() > Self::MAX_HEIGHT_M || delta[1].abs().max(delta[2].abs()) > Self::MAX_TILT_RAD {
            return Ok((*x, Settled { height_m: delta[0], tilt_rad: [delta[1], delta[2]], foot_speed_mps: 0.0, kept: true }));
        }
        out[2] += delta[0];
        let quat = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(x[6], x[3], x[4], x[5]));
        let turned = UnitQuaternion::from_scaled_axis(Vector3::new(delta[1], delta[2], 0.0)) * quat;
        out[3] = turned.i;
        out[4] = turned.j;
        out[5] = turned.k;
        out[6] = turned.w;
        self.data.load(&out, &Torques::zeros());
        let (q, v, _, d, _) = self.data.parts_with_scratch();
        let speed = dynamics::foot_velocities(model, d, q, v)?.iter().enumerate().filter(|(i, _)| mode.contains(*i)).fold(0.0f64, |m, (_, s)| m.max(s.norm()));
        let plus = impact_map(model, d, q, v, mode)?;
        for i in 0..NV {
            out[NQ + i] = plus.v_plus[i];
        }
        Ok((out, Settled { height_m: delta[0], tilt_rad: [delta[1], delta[2]], foot_speed_mps: speed, kept: false }))
    }
}
