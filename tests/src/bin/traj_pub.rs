//! Test publisher: sends `--count` Trajectory samples at `--rate-hz` (0: as fast as possible).
//! Each sample's content is derived from its sequence number so the subscriber can check it.

use clap::Parser;
use msgs::{process::PeriodicTimer, Bus, Delivery, Trajectory};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    prefix: String,
    #[arg(long, default_value_t = 10_000)]
    count: u64,
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    #[arg(long)]
    lossless: bool,
}

/// Fill a trajectory whose content encodes `seq` (checked by traj_sub).
pub fn fill(t: &mut Trajectory, seq: u64) {
    t.trajectory_id = seq + 1;
    t.knot_dt = 0.01;
    t.knot_count = 1 + (seq % 64) as u32;
    t.cost = seq as f64;
    for k in 0..t.knot_count as usize {
        t.knots[k].q[6] = 1.0;
        t.knots[k].u[0] = seq as f64;
        t.knots[k].k[431] = (seq + k as u64) as f64;
    }
}

fn main() {
    let a = Args::parse();
    let delivery = if a.lossless { Delivery::Lossless } else { Delivery::LatestWins };
    let bus = Bus::with_delivery(&a.prefix, "traj_pub", delivery).expect("bus");
    let mut publisher = bus.publisher::<Trajectory>().expect("publisher");
    // Give subscribers a moment to connect before the stream starts.
    std::thread::sleep(std::time::Duration::from_millis(100));
    let mut timer = (a.rate_hz > 0.0).then(|| PeriodicTimer::new((1e9 / a.rate_hz) as u64));
    for _ in 0..a.count {
        if let Some(t) = timer.as_mut() {
            t.wait();
        }
        let seq = publisher.next_seq();
        publisher.publish_with(|t| fill(t, seq)).expect("publish");
    }
    println!("{{\"sent\":{}}}", a.count);
}
