//! Test subscriber: receives Trajectory samples until `--idle-ms` pass without data (after the
//! first sample) and prints one JSON summary: counts, order violations, content errors, the largest
//! age of a received sample, and when each new publisher instance was first seen.

use std::time::Duration;

use clap::Parser;
use msgs::{monotonic_ns, Bus, Delivery, Trajectory, WaitOutcome};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    prefix: String,
    #[arg(long, default_value_t = 1000)]
    idle_ms: u64,
    #[arg(long)]
    lossless: bool,
    /// Drain with `latest()` (newest only) instead of `receive()` (every sample).
    #[arg(long)]
    latest: bool,
    #[arg(long, default_value_t = 8)]
    buffer: usize,
}

fn content_ok(t: &Trajectory) -> bool {
    let seq = t.header.seq;
    t.trajectory_id == seq + 1
        && t.knot_count == 1 + (seq % 64) as u32
        && t.cost == seq as f64
        && (0..t.knot_count as usize).all(|k| t.knots[k].u[0] == seq as f64 && t.knots[k].k[431] == (seq + k as u64) as f64)
}

fn main() {
    let a = Args::parse();
    let delivery = if a.lossless { Delivery::Lossless } else { Delivery::LatestWins };
    let bus = Bus::with_delivery(&a.prefix, "traj_sub", delivery).expect("bus");
    let mut sub = bus.subscriber::<Trajectory>(a.buffer).expect("subscriber");
    println!("ready");
    let (mut order_violations, mut content_errors, mut max_age_ns) = (0u64, 0u64, 0u64);
    let mut last: Option<(u64, u64)> = None;
    let mut first_seen_ns: Vec<u64> = Vec::new();
    let mut last_data = None::<u64>;
    loop {
        let outcome = sub.wait(Duration::from_millis(50)).expect("wait");
        let mut handle = |t: &Trajectory| {
            let now = monotonic_ns();
            max_age_ns = max_age_ns.max(now.saturating_sub(t.header.stamp_ns));
            if !content_ok(t) {
                content_errors += 1;
            }
            match last {
                Some((id, seq)) if id == t.header.publisher_id => {
                    if t.header.seq <= seq {
                        order_violations += 1;
                    }
                }
                _ => first_seen_ns.push(now),
            }
            last = Some((t.header.publisher_id, t.header.seq));
            last_data = Some(now);
        };
        if a.latest {
            if let Some(s) = sub.latest().expect("latest") {
                handle(&s);
            }
        } else {
            while let Some(s) = sub.receive().expect("receive") {
                handle(&s);
            }
        }
        let idle = last_data.map(|t| monotonic_ns() - t > a.idle_ms * 1_000_000).unwrap_or(false);
        if idle || outcome == WaitOutcome::Interrupted {
            break;
        }
    }
    let st = sub.stats();
    println!(
        "{}",
        serde_json::json!({
            "received": st.received, "lost": st.lost, "invalid": st.invalid,
            "publishers_seen": st.publishers_seen, "order_violations": order_violations,
            "content_errors": content_errors, "max_age_us": max_age_ns as f64 / 1e3,
            "first_seen_ns": first_seen_ns,
        })
    );
}
