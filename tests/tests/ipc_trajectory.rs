//! Real publisher and subscriber processes exchange Trajectory samples (~310 KB each) through
//! iceoryx2. If sequence numbers, loss accounting, content or the dead-node clean-up were wrong,
//! the counts below would not add up or the subscriber would never see the restarted publisher.

use std::time::Duration;

use process_tests::{last_json, serial, unique_prefix, ChildGuard};

const PUB: &str = env!("CARGO_BIN_EXE_traj_pub");
const SUB: &str = env!("CARGO_BIN_EXE_traj_sub");

#[test]
fn ten_thousand_trajectories_at_1khz_arrive_in_order_with_losses_counted() {
    let _g = serial();
    let prefix = unique_prefix("ipc_lw");
    let sub = ChildGuard::spawn(SUB, &["--prefix", &prefix, "--idle-ms", "1000"]);
    std::thread::sleep(Duration::from_millis(300));
    let publisher = ChildGuard::spawn(PUB, &["--prefix", &prefix, "--count", "10000", "--rate-hz", "1000"]);
    let (code, _) = publisher.finish(Duration::from_secs(60));
    assert_eq!(code, Some(0));
    let (_, out) = sub.finish(Duration::from_secs(10));
    let r = last_json(&out);
    eprintln!("latest-wins: {r}");
    let received = r["received"].as_u64().unwrap();
    let lost = r["lost"].as_u64().unwrap();
    assert_eq!(r["order_violations"], 0, "sequence numbers must strictly increase");
    assert_eq!(r["content_errors"], 0, "payload content must match its sequence number");
    assert_eq!(r["invalid"], 0);
    assert_eq!(r["publishers_seen"], 1);
    // Every sample is either received or counted as lost (the first few may precede the connection).
    assert!(received + lost <= 10_000 && received + lost >= 9_990, "received {received} + lost {lost}");
    assert!(received >= 9_000, "a subscriber that keeps up receives nearly all samples: {received}");
    // The newest sample is reachable within a loose bound (this is a shared, noisy VM).
    assert!(r["max_age_us"].as_f64().unwrap() < 200_000.0, "{r}");
}

#[test]
fn a_subscriber_that_falls_behind_on_latest_wins_counts_what_it_missed() {
    let _g = serial();
    let prefix = unique_prefix("ipc_slow");
    // Buffer 1, newest-only draining, publisher as fast as possible: most samples are overwritten.
    let sub = ChildGuard::spawn(SUB, &["--prefix", &prefix, "--idle-ms", "1000", "--latest", "--buffer", "1"]);
    std::thread::sleep(Duration::from_millis(300));
    let publisher = ChildGuard::spawn(PUB, &["--prefix", &prefix, "--count", "10000", "--rate-hz", "0"]);
    let (code, _) = publisher.finish(Duration::from_secs(60));
    assert_eq!(code, Some(0));
    let (_, out) = sub.finish(Duration::from_secs(10));
    let r = last_json(&out);
    eprintln!("slow subscriber: {r}");
    let (received, lost) = (r["received"].as_u64().unwrap(), r["lost"].as_u64().unwrap());
    assert!(lost > 0, "overwritten samples must be counted as lost: {r}");
    assert!(received + lost <= 10_000 && received + lost >= 9_000, "{r}");
    assert_eq!(r["order_violations"], 0);
    assert_eq!(r["content_errors"], 0);
}

#[test]
fn lossless_delivery_loses_nothing_even_when_the_publisher_outruns_the_subscriber() {
    let _g = serial();
    let prefix = unique_prefix("ipc_ll");
    // A buffer of 2 and an as-fast-as-possible publisher: with safe overflow this would drop samples.
    let sub = ChildGuard::spawn(SUB, &["--prefix", &prefix, "--idle-ms", "1000", "--lossless", "--buffer", "2"]);
    std::thread::sleep(Duration::from_millis(300));
    let publisher = ChildGuard::spawn(PUB, &["--prefix", &prefix, "--count", "10000", "--rate-hz", "0", "--lossless"]);
    let (code, _) = publisher.finish(Duration::from_secs(60));
    assert_eq!(code, Some(0));
    let (_, out) = sub.finish(Duration::from_secs(10));
    let r = last_json(&out);
    eprintln!("lossless: {r}");
    assert_eq!(r["received"], 10_000);
    assert_eq!(r["lost"], 0);
    assert_eq!(r["order_violations"], 0);
    assert_eq!(r["content_errors"], 0);
}

#[test]
fn subscriber_resumes_within_a_second_after_the_publisher_is_sigkilled_and_restarted() {
    let _g = serial();
    let prefix = unique_prefix("ipc_kill");
    let sub = ChildGuard::spawn(SUB, &["--prefix", &prefix, "--idle-ms", "2000"]);
    std::thread::sleep(Duration::from_millis(300));
    let first = ChildGuard::spawn(PUB, &["--prefix", &prefix, "--count", "1000000", "--rate-hz", "1000"]);
    std::thread::sleep(Duration::from_millis(700));
    first.signal(libc::SIGKILL);
    let _ = first.finish(Duration::from_secs(5));
    let restart_ns = msgs::monotonic_ns();
    let second = ChildGuard::spawn(PUB, &["--prefix", &prefix, "--count", "500", "--rate-hz", "1000"]);
    let (code, _) = second.finish(Duration::from_secs(30));
    assert_eq!(code, Some(0), "the restarted publisher must re-open its max_publishers service");
    let (_, out) = sub.finish(Duration::from_secs(10));
    let r = last_json(&out);
    eprintln!("kill/restart: {r}");
    assert_eq!(r["publishers_seen"], 2, "the subscriber must see the new publisher instance: {r}");
    assert_eq!(r["order_violations"], 0);
    let seen: Vec<u64> = r["first_seen_ns"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    let resumed_after_ms = (seen[1] as f64 - restart_ns as f64) / 1e6;
    assert!(resumed_after_ms > 0.0 && resumed_after_ms < 1000.0, "resumed {resumed_after_ms} ms after restart");
}
