//! Every `validate()` error path: a payload that is fine except for one field must be rejected
//! with an error naming that field, and the untouched payload must pass.

use msgs::*;

fn ok_header() -> Header {
    Header { schema_version: SCHEMA_VERSION, ..Default::default() }
}

fn ok_low_state() -> LowState {
    let mut s = LowState::default();
    s.header = ok_header();
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
    s.source = StateSource::Simulation as u8;
    s
}

fn ok_estimate() -> EstimatedState {
    let mut s = EstimatedState::default();
    s.header = ok_header();
    s
}

fn ok_trajectory() -> Box<Trajectory> {
    let mut t = Trajectory::new_boxed();
    t.header = ok_header();
    t.knot_count = 3;
    t.knot_dt = 0.01;
    for k in t.knots.iter_mut() {
        k.q[6] = 1.0;
    }
    t.transition_count = 1;
    t.transitions[0].mask_before = 0b0111;
    t.transitions[0].mask_after = 0b1111;
    t.transitions[0].knot_index = 1;
    t
}

fn field_of(e: ValidationError) -> String {
    match e {
        ValidationError::NotFinite { field }
        | ValidationError::QuaternionNorm { field, .. }
        | ValidationError::OutOfRange { field, .. }
        | ValidationError::Negative { field }
        | ValidationError::UnknownCode { field, .. }
        | ValidationError::Unchanged { field, .. }
        | ValidationError::AboveLimit { field, .. } => field,
        ValidationError::SchemaVersion { .. } => "header.schema_version".into(),
    }
}

#[test]
fn well_formed_payloads_pass() {
    assert_eq!(ok_low_state().validate(), Ok(()));
    assert_eq!(ok_estimate().validate(), Ok(()));
    assert_eq!(ok_trajectory().validate(), Ok(()));
    assert_eq!(GroundTruth { state: ok_estimate() }.validate(), Ok(()));
    let mut c = LowCmd::default();
    c.header = ok_header();
    assert_eq!(c.validate(), Ok(()));
}

#[test]
fn all_zero_payloads_are_valid_bit_patterns_but_fail_on_the_schema_version() {
    let t = Trajectory::new_boxed();
    assert!(matches!(t.validate(), Err(ValidationError::SchemaVersion { found: 0, .. })));
    assert!(matches!(LowState::default().validate(), Err(ValidationError::SchemaVersion { .. })));
}

#[test]
fn wrong_schema_version_is_rejected_on_every_topic() {
    let mut s = ok_low_state();
    s.header.schema_version = SCHEMA_VERSION + 1;
    assert!(matches!(s.validate(), Err(ValidationError::SchemaVersion { .. })));
    let mut c = LowCmd::default();
    c.header.schema_version = 99;
    assert!(c.validate().is_err());
    let mut o = OperatorCommand::default();
    o.mode = OperatorMode::Damp as u8;
    assert!(matches!(o.validate(), Err(ValidationError::SchemaVersion { .. })));
}

#[test]
fn low_state_nan_and_bad_quaternion_name_the_field() {
    let mut s = ok_low_state();
    s.motors[5].dq = f64::NAN;
    assert_eq!(field_of(s.validate().unwrap_err()), "motors[5].dq");
    let mut s = ok_low_state();
    s.imu.accelerometer[2] = f64::INFINITY;
    assert_eq!(field_of(s.validate().unwrap_err()), "imu.accelerometer[2]");
    let mut s = ok_low_state();
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.002];
    assert!(matches!(s.validate(), Err(ValidationError::QuaternionNorm { .. })));
    // Within tolerance passes.
    s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0005];
    assert!(s.validate().is_ok());
    let mut s = ok_low_state();
    s.source = 9;
    assert_eq!(field_of(s.validate().unwrap_err()), "source");
    let mut s = ok_low_state();
    s.foot_force[3] = f64::NAN;
    assert_eq!(field_of(s.validate().unwrap_err()), "foot_force[3]");
}

#[test]
fn low_cmd_rejects_nan_and_negative_gains() {
    let mut c = LowCmd::default();
    c.header = ok_header();
    c.motors[11].tau = f64::NAN;
    assert_eq!(field_of(c.validate().unwrap_err()), "motors[11].tau");
    c.motors[11].tau = 0.0;
    c.motors[2].kd = -1.0;
    assert_eq!(c.validate(), Err(ValidationError::Negative { field: "motors[2].kd".into() }));
}

#[test]
fn estimated_state_rejects_each_bad_field() {
    let cases: Vec<(Box<dyn Fn(&mut EstimatedState)>, &str)> = vec![
        (Box::new(|s| s.base_position[1] = f64::NAN), "base_position[1]"),
        (Box::new(|s| s.base_orientation_xyzw = [0.0; 4]), "base_orientation_xyzw"),
        (Box::new(|s| s.base_linear_velocity_world[0] = f64::NAN), "base_linear_velocity_world[0]"),
        (Box::new(|s| s.base_angular_velocity_body[2] = f64::NEG_INFINITY), "base_angular_velocity_body[2]"),
        (Box::new(|s| s.joint_q[7] = f64::NAN), "joint_q[7]"),
        (Box::new(|s| s.joint_dq[0] = f64::NAN), "joint_dq[0]"),
        (Box::new(|s| s.foot_position_world[2][1] = f64::NAN), "foot_position_world[2][1]"),
        (Box::new(|s| s.contact_probability[1] = 1.5), "contact_probability[1]"),
        (Box::new(|s| s.covariance_diagonal[17] = f64::NAN), "covariance_diagonal[17]"),
        (Box::new(|s| s.contact_mask = 0b1_0000), "contact_mask"),
        (Box::new(|s| s.health_flags = 1 << 7), "health_flags"),
    ];
    for (corrupt, field) in cases {
        let mut s = ok_estimate();
        corrupt(&mut s);
        assert_eq!(field_of(s.validate().unwrap_err()), field);
        let gt = GroundTruth { state: s };
        assert_eq!(field_of(gt.validate().unwrap_err()), field);
    }
}

#[test]
fn trajectory_rejects_counts_out_of_range_and_bad_knots() {
    let cases: Vec<(Box<dyn Fn(&mut Trajectory)>, &str)> = vec![
        (Box::new(|t| t.knot_count = MAX_KNOTS as u32 + 1), "knot_count"),
        (Box::new(|t| t.knot_count = 0), "knot_count"),
        (Box::new(|t| t.transition_count = MAX_TRANSITIONS as u32 + 1), "transition_count"),
        (Box::new(|t| t.knot_dt = 0.0), "knot_dt"),
        (Box::new(|t| t.knot_dt = f64::NAN), "knot_dt"),
        (Box::new(|t| t.cost = f64::NAN), "cost"),
        (Box::new(|t| t.knots[2].q[0] = f64::NAN), "knots[2].q[0]"),
        (Box::new(|t| t.knots[1].q[6] = 0.5), "knots[1].q[3..7]"),
        (Box::new(|t| t.knots[0].v[17] = f64::NAN), "knots[0].v[17]"),
        (Box::new(|t| t.knots[0].u[3] = f64::INFINITY), "knots[0].u[3]"),
        (Box::new(|t| t.knots[2].k[431] = f64::NAN), "knots[2].k[431]"),
        (Box::new(|t| t.knots[1].grf[3][2] = f64::NAN), "knots[1].grf[3][2]"),
        (Box::new(|t| t.knots[1].contact_mask = 16), "knots[1].contact_mask"),
        (Box::new(|t| t.transitions[0].knot_index = 3), "transitions[0].knot_index"),
        (Box::new(|t| t.transitions[0].mask_before = 0x20), "transitions[0].mask_before"),
        (Box::new(|t| t.transitions[0].mask_after = 0x10), "transitions[0].mask_after"),
        (Box::new(|t| t.transitions[0].mask_after = 0b0111), "transitions[0].mask_after"),
        (Box::new(|t| t.transitions[0].x_plus[5] = f64::NAN), "transitions[0].x_plus[5]"),
        (Box::new(|t| t.transitions[0].backward_extension[4][36] = f64::NAN), "transitions[0].backward_extension[4][36]"),
    ];
    for (corrupt, field) in cases {
        let mut t = ok_trajectory();
        corrupt(&mut t);
        assert_eq!(field_of(t.validate().unwrap_err()), field);
    }
    // Knots past knot_count are not inspected.
    let mut t = ok_trajectory();
    t.knots[10].q[0] = f64::NAN;
    assert!(t.validate().is_ok());
}

#[test]
fn small_topics_reject_unknown_codes_and_nan() {
    let mut e = ScenarioEvent::default();
    e.header = ok_header();
    e.kind = ScenarioEventKind::Push as u8;
    assert!(e.validate().is_ok());
    e.vector[1] = f64::NAN;
    assert_eq!(field_of(e.validate().unwrap_err()), "vector[1]");
    e.vector[1] = 0.0;
    e.kind = 42;
    assert_eq!(field_of(e.validate().unwrap_err()), "kind");

    let mut o = OperatorCommand::default();
    o.header = ok_header();
    o.mode = 0;
    assert_eq!(field_of(o.validate().unwrap_err()), "mode");
    o.mode = OperatorMode::EStop as u8;
    assert!(o.validate().is_ok());

    let mut l = LoopStats::default();
    l.header = ok_header();
    assert!(l.validate().is_ok());
    l.jitter_p99_us = f64::NAN;
    assert_eq!(field_of(l.validate().unwrap_err()), "jitter_p99_us");
}

#[test]
fn trajectory_knot_lookup_uses_robot_time_and_zero_order_hold() {
    let mut t = ok_trajectory();
    t.t0_robot_ns = 1_000_000_000;
    assert_eq!(t.knot_at(999_999_999), None);
    assert_eq!(t.knot_at(1_000_000_000), Some(0));
    assert_eq!(t.knot_at(1_019_999_999), Some(1));
    assert_eq!(t.knot_at(1_029_999_999), Some(2));
    assert_eq!(t.knot_at(1_030_000_001), None);
    assert_eq!(t.end_robot_ns(), 1_030_000_000);
}

#[test]
fn published_header_is_stamped_and_invalid_samples_are_counted_not_delivered() {
    let prefix = format!("hqt_msgs_val_{}", std::process::id());
    let bus = Bus::new(&prefix, "validate_test").unwrap();
    let mut publisher = bus.publisher::<EstimatedState>().unwrap();
    let mut subscriber = bus.subscriber::<EstimatedState>(8).unwrap();
    publisher.publish_with(|s| *s = ok_estimate()).unwrap();
    publisher.publish_with(|s| { *s = ok_estimate(); s.joint_q[0] = f64::NAN; }).unwrap();
    publisher.publish_with(|s| { *s = ok_estimate(); s.robot_time_ns = 7; }).unwrap();
    let mut invalid_fields = Vec::new();
    let first = subscriber.receive_with(|e| invalid_fields.push(e.clone())).unwrap().unwrap();
    assert_eq!(first.header.seq, 0);
    assert_eq!(first.header.schema_version, SCHEMA_VERSION);
    assert_eq!(first.header.publisher_id, publisher.publisher_id());
    drop(first);
    let second = subscriber.receive_with(|e| invalid_fields.push(e.clone())).unwrap().unwrap();
    assert_eq!(second.robot_time_ns, 7);
    assert_eq!(second.header.seq, 2);
    let stats = subscriber.stats();
    assert_eq!((stats.received, stats.invalid), (2, 1));
    assert_eq!(invalid_fields.len(), 1);
    // The rejected sample is counted as invalid, not also as lost.
    assert_eq!(stats.lost, 0);
}
