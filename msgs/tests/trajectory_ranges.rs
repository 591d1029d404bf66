//! A Trajectory that passes `validate()` must be safe to do time arithmetic on: `knot_dt` and
//! `t0_robot_ns` are bounded (the error names the field), and `end_robot_ns()` saturates instead
//! of overflowing (a panic in dev builds, a silent wrap in release).

use msgs::*;

fn ok_trajectory() -> Box<Trajectory> {
    let mut t = Trajectory::new_boxed();
    t.header.schema_version = SCHEMA_VERSION;
    t.knot_count = MAX_KNOTS as u32;
    t.knot_dt = 0.01;
    for k in t.knots.iter_mut() {
        k.q[6] = 1.0;
    }
    t
}

#[test]
fn knot_dt_above_its_limit_is_rejected_naming_the_field() {
    let mut t = ok_trajectory();
    t.knot_dt = MAX_KNOT_DT_S;
    assert_eq!(t.validate(), Ok(()), "the limit itself is allowed");
    for dt in [MAX_KNOT_DT_S * 1.0001, 1e300, f64::MAX] {
        t.knot_dt = dt;
        match t.validate() {
            Err(ValidationError::AboveLimit { field, value, max }) => {
                assert_eq!((field.as_str(), value, max), ("knot_dt", dt, MAX_KNOT_DT_S));
            }
            other => panic!("knot_dt = {dt}: {other:?}"),
        }
    }
}

#[test]
fn t0_near_u64_max_is_rejected_naming_the_field() {
    let mut t = ok_trajectory();
    t.t0_robot_ns = MAX_T0_ROBOT_NS;
    assert_eq!(t.validate(), Ok(()));
    for t0 in [MAX_T0_ROBOT_NS + 1, u64::MAX - 1, u64::MAX] {
        t.t0_robot_ns = t0;
        assert_eq!(t.validate(), Err(ValidationError::OutOfRange { field: "t0_robot_ns".into(), value: t0, max: MAX_T0_ROBOT_NS }));
    }
}

#[test]
fn a_validated_plan_ends_without_overflow_and_leaves_room_for_a_timeout() {
    let mut t = ok_trajectory();
    t.t0_robot_ns = MAX_T0_ROBOT_NS;
    t.knot_dt = MAX_KNOT_DT_S;
    assert_eq!(t.validate(), Ok(()));
    let end = t.end_robot_ns();
    assert_eq!(end, MAX_T0_ROBOT_NS + MAX_KNOTS as u64 * 1_000_000_000);
    // A timeout of an hour on top still fits.
    assert!(end.checked_add(3_600_000_000_000).is_some());
}

#[test]
fn end_robot_ns_saturates_on_an_unvalidated_plan() {
    // Shared memory can hold anything; the arithmetic must not panic even before validation.
    let mut t = ok_trajectory();
    t.t0_robot_ns = u64::MAX - 5;
    t.knot_dt = 1e300;
    assert_eq!(t.end_robot_ns(), u64::MAX);
    t.knot_dt = f64::NAN;
    assert_eq!(t.end_robot_ns(), u64::MAX - 5);
}
