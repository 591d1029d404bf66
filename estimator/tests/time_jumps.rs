//! Robot-time discontinuities: a forward gap beyond `MAX_GAP_NS` or any backward step resets the
//! filter (flagged `HEALTH_TIME_RESET`, counted) instead of integrating it; a sample far in the
//! future costs one bounded update, not an unbounded prediction loop.

use std::time::{Duration, Instant};

use estimator::{Estimator, EstimatorConfig, TimeJump, MAX_GAP_NS, TIME_RESET_FLAG_NS};
use msgs::{EstimatedState, LowState, StateSource, HEALTH_TIME_RESET};

const MS: u64 = 1_000_000;

fn standing(t_ns: u64, feet_n: f64) -> LowState {
    let mut s = LowState::default();
    s.robot_time_ns = t_ns;
    s.source = StateSource::Simulation as u8;
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
    s.imu.accelerometer = [0.0, 0.0, robot::GRAVITY];
    s.foot_force = [feet_n; 4];
    for (m, q) in s.motors.iter_mut().zip(robot::STAND_POSE) {
        m.q = q;
    }
    s
}

/// An estimator that has stood for 200 ms (robot time 1 s .. 1.2 s).
fn settled() -> (Estimator, EstimatedState, u64) {
    let mut est = Estimator::new(&EstimatorConfig::default()).unwrap();
    let mut out = EstimatedState::default();
    let mut t = 1_000 * MS;
    for _ in 0..200 {
        t += MS;
        est.update(&standing(t, 32.0), &mut out);
    }
    assert_eq!(out.contact_mask, 0b1111);
    (est, out, t)
}

#[test]
fn a_sample_far_in_the_future_is_one_bounded_update_that_resets_and_flags() {
    let (mut est, before, t) = settled();
    // 10^18 ns ahead: 2·10^14 prediction steps if the gap were integrated.
    let far = t + 1_000_000_000_000_000_000;
    let h = std::thread::spawn(move || {
        let mut out = EstimatedState::default();
        let started = Instant::now();
        est.update(&standing(far, 32.0), &mut out);
        (est, out, started.elapsed())
    });
    let end = Instant::now() + Duration::from_secs(5);
    while !h.is_finished() {
        assert!(Instant::now() < end, "update on a far-future sample did not return within 5 s (unbounded gap integration)");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (mut est, out, took) = h.join().unwrap();
    assert!(took < Duration::from_millis(100), "{took:?}");
    assert!(out.has_health(HEALTH_TIME_RESET), "flags {:#b}", out.health_flags);
    assert_eq!(est.time_resets(), 1);
    assert_eq!(est.last_time_jump(), Some(TimeJump { from_ns: t, to_ns: far }));
    // Reset where it was, at rest.
    for k in 0..3 {
        assert!((out.base_position[k] - before.base_position[k]).abs() < 1e-6, "{:?} vs {:?}", out.base_position, before.base_position);
        assert_eq!(out.base_linear_velocity_world[k], 0.0);
    }
    // The flag stays for TIME_RESET_FLAG_NS of robot time, then clears; no further reset.
    let mut o = EstimatedState::default();
    let mut tt = far;
    while tt < far + TIME_RESET_FLAG_NS - MS {
        tt += MS;
        est.update(&standing(tt, 32.0), &mut o);
        assert!(o.has_health(HEALTH_TIME_RESET), "flag cleared early at +{} ms", (tt - far) / MS);
    }
    est.update(&standing(far + TIME_RESET_FLAG_NS + MS, 32.0), &mut o);
    assert!(!o.has_health(HEALTH_TIME_RESET));
    assert_eq!(est.time_resets(), 1);
    assert!(o.base_position[2] > 0.2 && o.base_position[2] < 0.35, "height {}", o.base_position[2]);
}

#[test]
fn a_gap_up_to_the_bound_is_integrated_and_a_longer_one_resets() {
    let (mut est, _, t) = settled();
    let mut out = EstimatedState::default();
    est.update(&standing(t + MAX_GAP_NS, 32.0), &mut out);
    assert!(!out.has_health(HEALTH_TIME_RESET) && est.time_resets() == 0, "a {} ms gap is integrated", MAX_GAP_NS / MS);
    let t = t + MAX_GAP_NS;
    est.update(&standing(t + MAX_GAP_NS + 1, 32.0), &mut out);
    assert!(out.has_health(HEALTH_TIME_RESET));
    assert_eq!(est.time_resets(), 1);
}

#[test]
fn backward_time_resets_and_contact_detection_keeps_working() {
    let (mut est, _, t) = settled();
    let mut out = EstimatedState::default();
    // The feet start to unload just before the jump: a lift-off is pending (not yet debounced).
    let t = t + MS;
    est.update(&standing(t, 0.0), &mut out);
    assert_eq!(out.contact_mask, 0b1111);
    // The bridge restarted: its clock starts again near zero.
    let mut t2 = 5 * MS;
    est.update(&standing(t2, 0.0), &mut out);
    assert!(out.has_health(HEALTH_TIME_RESET), "flags {:#b}", out.health_flags);
    assert_eq!(est.last_time_jump(), Some(TimeJump { from_ns: t, to_ns: t2 }));
    // On the new clock, a lift-off (no foot force) is debounced in a few ms of the new time, not
    // after the old clock's time is reached again.
    for _ in 0..10 {
        t2 += MS;
        est.update(&standing(t2, 0.0), &mut out);
    }
    assert_eq!(out.contact_mask, 0, "lift-off not detected after the backward jump");
    assert_eq!(est.time_resets(), 1);
    assert!(out.base_position.iter().chain(&out.base_linear_velocity_world).all(|v| v.is_finite()));
}

#[test]
fn a_long_stale_prediction_is_bounded_too() {
    let (mut est, _, _) = settled();
    let h = std::thread::spawn(move || {
        let mut out = EstimatedState::default();
        assert!(est.predict_only(1e9, &mut out)); // the process was stopped for 30 years
        (est, out)
    });
    let end = Instant::now() + Duration::from_secs(5);
    while !h.is_finished() {
        assert!(Instant::now() < end, "a 1e9 s stale prediction did not return within 5 s");
        std::thread::sleep(Duration::from_millis(5));
    }
    let (mut est, mut out) = h.join().unwrap();
    assert!(est.predict_only(f64::NAN, &mut out));
    assert!(out.base_position.iter().all(|v| v.is_finite()));
}
