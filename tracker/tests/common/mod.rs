//! Helpers shared by the tracker's tests (each test binary uses some of them).
#![allow(dead_code)]

use msgs::{EstimatedState, Trajectory};
use tracker::{StandConfig, StandPlanner, TrackingLaw};

/// Robot time of a test plan's t₀, ns.
pub const T0: u64 = 1_000_000_000;

/// An estimate `t_rel` s after t₀ at configuration `q` (SDK layout), at rest, with `mask` in contact.
pub fn estimate(t_rel: f64, mask: u8, q: &[f64; 19]) -> EstimatedState {
    let mut e = EstimatedState::default();
    e.robot_time_ns = T0 + (t_rel * 1e9).round() as u64;
    e.contact_mask = mask;
    e.set_from_qv(q, &[0.0; 18]);
    e.base_position[0] = 0.0;
    e
}

/// The tracking law on the A1 model.
pub fn law() -> TrackingLaw {
    let model = dynamics::Model::a1().unwrap();
    let map = dynamics::MotorMap::new(&model).unwrap();
    TrackingLaw::new(model, map)
}

/// A final plan that holds the stand for `knots` × 10 ms from robot time `t0_ns`.
pub fn stand_plan(id: u64, t0_ns: u64, knots: usize) -> Box<Trajectory> {
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().canonical().clone();
    let mut t = Trajectory::new_boxed();
    t.trajectory_id = id;
    t.t0_robot_ns = t0_ns;
    t.knot_dt = 0.01;
    t.knot_count = knots as u32;
    t.final_plan = 1;
    for kn in &mut t.knots[..knots] {
        kn.q = stand.q;
        kn.u = stand.u;
        kn.k.copy_from_slice(&stand.k);
        kn.contact_mask = 0b1111;
    }
    t
}
