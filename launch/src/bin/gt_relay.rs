//! Ground-truth relay: republishes the simulator's `GroundTruth` as `EstimatedState`, the
//! estimator's stand-in for experiments (swapped live with `launch --control … swap estimator
//! gt_relay`). Wakes on each GroundTruth; sends READY under systemd once its ports are open.

use std::time::Duration;

use clap::Parser;
use msgs::process::{init, shutdown_requested, CommonArgs, SystemdNotify};
use msgs::{Bus, EstimatedState, GroundTruth};
use tracing::info;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
}

fn main() {
    let a = Args::parse();
    let ctx = init("gt_relay", &a.common);
    let bus = Bus::new(&ctx.prefix, "gt_relay").expect("bus");
    let mut truth = bus.subscriber::<GroundTruth>(16).expect("GroundTruth subscriber");
    let mut out = bus.publisher::<EstimatedState>().expect("EstimatedState publisher");
    let sd = SystemdNotify::ready("relaying GroundTruth as EstimatedState");
    let beat = sd.heartbeat();
    let mut relayed = 0u64;
    while !shutdown_requested() {
        let _ = truth.wait(Duration::from_millis(10));
        match truth.latest() {
            Ok(Some(gt)) => {
                let st = gt.state;
                if out.publish_with(|e| *e = st).is_ok() {
                    relayed += 1;
                }
            }
            Ok(None) => {}
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
        beat.beat();
    }
    sd.stopping();
    info!(relayed, "stopping");
    println!("HILQR_SUMMARY {{\"relayed\":{relayed}}}");
}
