//! Test program: publishes a standing robot's `LowState` at 1 kHz (stand pose, level IMU, loaded
//! feet), with optional NaN samples and a gap, for the estimator's process tests.

use clap::Parser;
use msgs::process::PeriodicTimer;
use msgs::{Bus, LowState, StateSource};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    prefix: String,
    /// Samples to publish.
    #[arg(long, default_value_t = 1000)]
    count: u64,
    /// Every Nth sample carries a NaN joint position (0: never).
    #[arg(long, default_value_t = 0)]
    nan_every: u64,
    /// Stop publishing for --gap-ms after this sample index (0: no gap).
    #[arg(long, default_value_t = 0)]
    gap_after: u64,
    #[arg(long, default_value_t = 100)]
    gap_ms: u64,
    /// Robot-time discontinuities: `INDEX:TIME_NS` sets the robot time of sample INDEX to
    /// TIME_NS (earlier: a clock reset; far later: a corrupt or far-ahead time); later samples
    /// continue 1 ms apart from there. Repeatable.
    #[arg(long = "jump", value_parser = parse_jump)]
    jumps: Vec<(u64, u64)>,
}

fn parse_jump(s: &str) -> Result<(u64, u64), String> {
    let (i, t) = s.split_once(':').ok_or("expected INDEX:TIME_NS")?;
    Ok((i.parse().map_err(|e| format!("{e}"))?, t.parse().map_err(|e| format!("{e}"))?))
}

fn main() {
    let a = Args::parse();
    let bus = Bus::new(&a.prefix, "est_feeder").expect("bus");
    let mut publisher = bus.publisher::<LowState>().expect("publisher");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let mut timer = PeriodicTimer::new(1_000_000);
    let mut robot_ns = 0u64;
    let mut nans = 0;
    for i in 0..a.count {
        timer.wait();
        if a.gap_after > 0 && i == a.gap_after {
            std::thread::sleep(std::time::Duration::from_millis(a.gap_ms));
            robot_ns += a.gap_ms * 1_000_000;
            timer = PeriodicTimer::new(1_000_000);
        }
        robot_ns += 1_000_000;
        if let Some(&(_, t)) = a.jumps.iter().find(|(at, _)| *at == i) {
            robot_ns = t;
        }
        let nan = a.nan_every > 0 && i % a.nan_every == a.nan_every - 1;
        nans += nan as u64;
        publisher
            .publish_with(|s| {
                s.robot_time_ns = robot_ns;
                s.source = StateSource::Simulation as u8;
                s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
                s.imu.accelerometer = [0.0, 0.0, 9.81];
                s.foot_force = [32.0; 4];
                for (m, q) in s.motors.iter_mut().zip(robot::STAND_POSE) {
                    m.q = if nan { f64::NAN } else { q };
                }
            })
            .expect("publish");
    }
    println!("{{\"sent\":{},\"nans\":{nans}}}", a.count);
}
