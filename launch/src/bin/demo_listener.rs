//! Demo subscriber of the default stack: sleeps on `LowState` events, measures one-way latency
//! and losses, and reports them to the launcher when asked to stop. Under systemd (`NOTIFY_SOCKET`)
//! it sends READY once its port is open and beats the watchdog once per loop iteration.

use std::time::Duration;

use clap::Parser;
use msgs::process::{init, shutdown_requested, CommonArgs, SystemdNotify};
use msgs::{monotonic_ns, Bus, LowState};
use tracing::info;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Exit with status 3 after this many ms (to exercise the launcher's restarts).
    #[arg(long)]
    crash_after_ms: Option<u64>,
    /// Block the loop forever after this many ms (a stalled control loop, to exercise the systemd
    /// watchdog: the keep-alives must stop while the process stays alive).
    #[arg(long)]
    stall_after_ms: Option<u64>,
}

fn main() {
    let a = Args::parse();
    let ctx = init("demo_listener", &a.common);
    let bus = Bus::new(&ctx.prefix, "demo_listener").expect("bus");
    let mut sub = bus.subscriber::<LowState>(16).expect("LowState subscriber");
    // Every port is open: only now READY=1 (and the watchdog helper, if systemd asked for one).
    let sd = SystemdNotify::ready("listening to LowState");
    let beat = sd.heartbeat();
    let start = monotonic_ns();
    let mut lat_us: Vec<f64> = Vec::with_capacity(1 << 16);
    // Sequence number of the first sample received (0: nothing published before it was missed).
    let mut first_seq: Option<u64> = None;
    while !shutdown_requested() {
        if a.crash_after_ms.is_some_and(|ms| monotonic_ns() - start > ms * 1_000_000) {
            eprintln!("demo_listener: crashing on purpose");
            std::process::exit(3);
        }
        if a.stall_after_ms.is_some_and(|ms| monotonic_ns() - start > ms * 1_000_000) {
            eprintln!("demo_listener: stalling the loop on purpose");
            while !shutdown_requested() {
                std::thread::sleep(Duration::from_millis(10));
            }
            break;
        }
        let _ = sub.wait(Duration::from_millis(100));
        while let Some(s) = sub.receive().expect("receive") {
            let now = monotonic_ns();
            first_seq.get_or_insert(s.header.seq);
            if lat_us.len() < lat_us.capacity() {
                lat_us.push((now - s.header.stamp_ns) as f64 / 1e3);
            }
        }
        // One healthy iteration (woken by data or by the wait's timeout, work done).
        beat.beat();
    }
    sd.stopping();
    lat_us.sort_by(|a, b| a.total_cmp(b));
    let p = |q: f64| if lat_us.is_empty() { 0.0 } else { lat_us[((lat_us.len() - 1) as f64 * q).round() as usize] };
    let st = sub.stats();
    info!(received = st.received, lost = st.lost, "stopping");
    println!(
        "HILQR_SUMMARY {{\"received\":{},\"first_seq\":{},\"lost\":{},\"invalid\":{},\"latency_p50_us\":{:.1},\"latency_p99_us\":{:.1}}}",
        st.received,
        first_seq.map_or("null".to_string(), |s| s.to_string()),
        st.lost,
        st.invalid,
        p(0.5),
        p(0.99)
    );
}
