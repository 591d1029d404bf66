//! Test helper: publishes a `LowCmd` at a fixed rate, as a tracker would, until killed.
//!
//! Every joint gets the stand pose with Kp 20, Kd 0.5 and a feed-forward torque that changes on
//! every sample (0.5 N·m + (seq mod 64)/256), so a receiver can tell fresh commands from repeats.
//! Used by hal's process-level tests and its loop benchmark; not part of the robot stack.

use std::time::Duration;

use clap::Parser;
use msgs::process::{install_shutdown_handler, shutdown_requested, PeriodicTimer};
use msgs::{Bus, LowCmd, MotorCmd};
use robot::wire::MODE_SERVO;
use robot::STAND_POSE;

#[derive(Parser)]
struct Args {
    /// Stack prefix.
    #[arg(long)]
    prefix: String,
    /// Publish rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    seconds: Option<f64>,
}

/// The feed-forward torque of sample `seq`, N·m.
fn tau_of(seq: u64) -> f64 {
    0.5 + (seq % 64) as f64 / 256.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    install_shutdown_handler();
    let bus = Bus::new(&args.prefix, "hal_test_commander")?;
    let mut publisher = bus.publisher::<LowCmd>()?;
    let mut timer = PeriodicTimer::new((1e9 / args.rate_hz) as u64);
    let end = args.seconds.map(|s| std::time::Instant::now() + Duration::from_secs_f64(s));
    let mut seq = 0u64;
    println!("ready");
    while !shutdown_requested() && end.is_none_or(|e| std::time::Instant::now() < e) {
        let tau = tau_of(seq);
        publisher.publish_with(|c| {
            for (i, m) in c.motors.iter_mut().enumerate() {
                *m = MotorCmd { q: STAND_POSE[i], dq: 0.0, tau, kp: 20.0, kd: 0.5, motor_mode: MODE_SERVO, _pad: [0; 7] };
            }
        })?;
        seq += 1;
        timer.wait();
    }
    Ok(())
}
