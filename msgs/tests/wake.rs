//! `wait_any`: a notification on any one of several topics ends the wait, and the notifications
//! it saw are consumed.

use std::time::Duration;

use msgs::{wait_any, Bus, EstimatedState, LowCmd, WaitOutcome};

#[test]
fn a_notification_on_either_topic_ends_the_wait_and_is_consumed() {
    let prefix = format!("hqt_msgs_wake_{}", std::process::id());
    let bus = Bus::new(&prefix, "wake_test").unwrap();
    let est = bus.subscriber::<EstimatedState>(4).unwrap();
    let plan = bus.subscriber::<LowCmd>(2).unwrap();
    let mut plan_pub = bus.publisher::<LowCmd>().unwrap();
    let mut est_pub = bus.publisher::<EstimatedState>().unwrap();

    assert_eq!(wait_any(&[&est, &plan], Duration::from_millis(20)).unwrap(), WaitOutcome::TimedOut);

    // The second source wakes it (a wait on the first alone would sleep to its timeout).
    plan_pub.publish_with(|t| *t = LowCmd::default()).unwrap();
    assert_eq!(wait_any(&[&est, &plan], Duration::from_secs(5)).unwrap(), WaitOutcome::Notified);
    // Consumed: the next wait sleeps to its timeout instead of returning at once.
    assert_eq!(wait_any(&[&est, &plan], Duration::from_millis(20)).unwrap(), WaitOutcome::TimedOut);

    est_pub.publish_with(|s| *s = EstimatedState::default()).unwrap();
    assert_eq!(wait_any(&[&est, &plan], Duration::from_secs(5)).unwrap(), WaitOutcome::Notified);
    assert_eq!(wait_any(&[&est, &plan], Duration::from_millis(20)).unwrap(), WaitOutcome::TimedOut);
}

#[test]
fn no_sources_is_an_error_not_a_sleep() {
    assert!(wait_any(&[], Duration::from_millis(1)).is_err());
}
