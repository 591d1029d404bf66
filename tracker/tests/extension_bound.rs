//! The forward extension (paper III-D, late event) is followed only for the span it covers,
//! `EXTENSION_KNOTS` knots after the event: a robot that stays in the old contact mode longer is
//! not held on the extension's last state forever.

use msgs::{Trajectory, EXTENSION_KNOTS};
use tracker::{Following, StandConfig, StandPlanner};

mod common;
use common::{estimate, law};

const DT: f64 = 0.02;
use common::T0;
const EVENT_S: f64 = 0.095;

/// 30 knots; leg 0 lifts off in knot 4 (at 0.095 s) and stays up.
fn plan() -> Box<Trajectory> {
    let stand = StandPlanner::new(&StandConfig::default()).unwrap().canonical().clone();
    let mut t = Trajectory::new_boxed();
    t.trajectory_id = 7;
    t.t0_robot_ns = T0;
    t.knot_dt = DT;
    t.knot_count = 30;
    for k in 0..30 {
        let kn = &mut t.knots[k];
        kn.q = stand.q;
        kn.u = stand.u;
        kn.k.copy_from_slice(&stand.k);
        kn.contact_mask = if k <= 4 { 0b1111 } else { 0b1110 };
    }
    t.transition_count = 1;
    let tr = &mut t.transitions[0];
    tr.knot_index = 4;
    tr.mask_before = 0b1111;
    tr.mask_after = 0b1110;
    tr.time_s = EVENT_S;
    for e in 0..EXTENSION_KNOTS {
        let mut x = [0.0; 37];
        x[..19].copy_from_slice(&stand.q);
        x[0] = 0.100 + 0.001 * e as f64;
        tr.forward_extension[e] = x;
        tr.backward_extension[e] = x;
    }
    t
}

#[test]
fn the_forward_extension_is_followed_only_while_it_covers_the_time_since_the_event() {
    let p = plan();
    let span = EXTENSION_KNOTS as f64 * DT;
    let mut law = law();
    // Just inside the span: the last extension sample.
    let o = law.track(&p, &estimate(EVENT_S + span - 0.002, 0b1111, &p.knots[0].q)).unwrap();
    assert_eq!(o.following, Following::ForwardExtension);
    assert!((o.error[0] + 0.104).abs() < 1e-9, "{}", o.error[0]);
    // Past the span, and far past it: no longer the extension (the plan has no state for a robot
    // that stayed in the old mode that long; the mismatch rule takes over).
    for late in [span + 0.002, 0.3, 0.45] {
        let o = law.track(&p, &estimate(EVENT_S + late, 0b1111, &p.knots[0].q)).unwrap();
        assert_ne!(o.following, Following::ForwardExtension, "{late} s after the event");
    }
}
