//! The tracker executes the baselines' plans faithfully: the same trot run with the leg control
//! in-process and through `BaselinePlanner::fill` → `tracker::TrackingLaw::track`, compared
//! (`examples/faithful/core.rs`; the example prints the 10 s figures).
//!
//! Measured (10 s: stand 0.5 s, ramp 1 s, 8.5 s at 0.2 m/s; dev profile and release alike): knot-0
//! torque difference 1.3e-15 N·m (rounding), base position difference at most 5.9 mm (Convex MPC)
//! and 2.7 mm (Instant QP), distances 1.778 / 1.784 m and 1.759 / 1.760 m — not zero because the simulator
//! folds the boards' PD into its implicit step, and the encoding gives a swing leg joint PD where
//! the in-process command gives torque with joint damping only. The bounds below leave a margin
//! over those numbers and fail for any encoding error of a few tenths of a N·m. These figures are
//! with the boards' targets at the sample's reference (lookahead 0), as the in-process command
//! sets them; with the stack's one-tick lookahead the knot-0 torque differs by design (0.14 N·m at
//! most) and the runs are closer (3.2 / 1.1 mm).

#[path = "../examples/faithful/core.rs"]
#[allow(dead_code)]
mod faithful_core;

use centroidal::PlannerKind;

/// The encoding: with the boards' targets at the sample's reference, as the in-process command
/// sets them.
#[test]
fn the_tracker_reproduces_the_in_process_trot() {
    for kind in [PlannerKind::ConvexMpc, PlannerKind::InstantQp] {
        let c = faithful_core::compare(kind, 10.0, 0.0).unwrap();
        eprintln!("{kind:?}: {c:?}");
        assert_eq!(c.ticks, 10_000);
        assert!(!c.fell, "{kind:?}: {c:?}");
        // Knot 0 is the controller's command at the estimate, to rounding.
        assert!(c.max_knot0_torque_diff < 1e-9, "{kind:?}: knot 0 differs by {} N·m", c.max_knot0_torque_diff);
        // The comparison must have compared something: ticks where the in-process torque exceeded
        // the limit are skipped (the tracker clamps there), and there are none on this trot.
        assert_eq!(c.clamped_ticks, 0, "{kind:?}");
        // Both runs walk (0.1 m of ramp + 8.5 s at 0.2 m/s = 1.8 m commanded) and stay together.
        assert!(c.distance_in_process_m > 1.6 && c.distance_tracker_m > 1.6, "{kind:?}: {c:?}");
        assert!(c.max_base_position_diff_m < 0.012, "{kind:?}: base {} m apart", c.max_base_position_diff_m);
        assert!((c.distance_in_process_m - c.distance_tracker_m).abs() < 0.012, "{kind:?}: {c:?}");
    }
}

/// Measured 3.2 mm (Convex MPC) and 1.1 mm (Instant QP), 2026-12-24; about twice that.
const BASE_DIFF_WITH_LOOKAHEAD_M: f64 = 0.006;

/// The stack's tracker takes the boards' targets one tick ahead (they evaluate the PD after the
/// step), which the in-process command does not: the runs then differ by design, but both walk
/// the same trot and stay close.
#[test]
fn the_tracker_with_its_board_lookahead_walks_the_same_trot() {
    for kind in [PlannerKind::ConvexMpc, PlannerKind::InstantQp] {
        let c = faithful_core::compare(kind, 10.0, tracker::law::DEFAULT_BOARD_LOOKAHEAD_S).unwrap();
        eprintln!("{kind:?} with lookahead: {c:?}");
        assert!(!c.fell, "{kind:?}: {c:?}");
        assert!(c.distance_in_process_m > 1.6 && c.distance_tracker_m > 1.6, "{kind:?}: {c:?}");
        assert!(c.max_base_position_diff_m < BASE_DIFF_WITH_LOOKAHEAD_M, "{kind:?}: base {} m apart", c.max_base_position_diff_m);
    }
}
