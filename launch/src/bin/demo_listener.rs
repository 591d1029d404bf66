//! Demo subscriber of the default stack: sleeps on `LowState` events, measures one-way latency
//! and losses, and reports them to the launcher when asked to stop.

use std::time::Duration;

use clap::Parser;
use msgs::process::{init, shutdown_requested, CommonArgs};
use msgs::{monotonic_ns, Bus, LowState};
use tracing::info;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Exit with status 3 after this many ms (to exercise the launcher's restarts).
    #[arg(long)]
    crash_after_ms: Option<u64>,
}

fn main() {
    let a = Args::parse();
    let ctx = init("demo_listener", &a.common);
    let bus = Bus::new(&ctx.prefix, "demo_listener").expect("bus");
    let mut sub = bus.subscriber::<LowState>(16).expect("LowState subscriber");
    let start = monotonic_ns();
    let mut lat_us: Vec<f64> = Vec::with_capacity(1 << 16);
    while !shutdown_requested() {
        if a.crash_after_ms.is_some_and(|ms| monotonic_ns() - start > ms * 1_000_000) {
            eprintln!("demo_listener: crashing on purpose");
            std::process::exit(3);
        }
        let _ = sub.wait(Duration::from_millis(100));
        while let Some(s) = sub.receive().expect("receive") {
            let now = monotonic_ns();
            if lat_us.len() < lat_us.capacity() {
                lat_us.push((now - s.header.stamp_ns) as f64 / 1e3);
            }
        }
    }
    lat_us.sort_by(|a, b| a.total_cmp(b));
    let p = |q: f64| if lat_us.is_empty() { 0.0 } else { lat_us[((lat_us.len() - 1) as f64 * q).round() as usize] };
    let st = sub.stats();
    info!(received = st.received, lost = st.lost, "stopping");
    println!(
        "HILQR_SUMMARY {{\"received\":{},\"lost\":{},\"invalid\":{},\"latency_p50_us\":{:.1},\"latency_p99_us\":{:.1}}}",
        st.received,
        st.lost,
        st.invalid,
        p(0.5),
        p(0.99)
    );
}
