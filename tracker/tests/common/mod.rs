//! Helpers shared by the tracker's law tests.

use msgs::EstimatedState;
use tracker::TrackingLaw;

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
