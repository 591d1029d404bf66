//! The hal's loop against the fake robot on 127.0.0.1: wake-up lateness of the hal's 1 kHz timer
//! and the period jitter of the command stream as the robot receives it, with a LowCmd feeder
//! thread so the forward path (clamp + map + encode) runs every cycle.
//!
//! `cargo run --release -p hal --example loop_jitter -- [--seconds 5] [--rate-hz 1000] [--json]`

use std::time::Duration;

use hal::fake_robot::FakeRobot;
use hal::safety::CommandKind;
use hal::HalConfig;
use msgs::process::{request_shutdown, shutdown_requested, PeriodicTimer};
use msgs::{Bus, LowCmd};

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1).cloned())
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    robot::stats::percentile_sorted(sorted, p).unwrap_or(0.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let json = std::env::args().any(|a| a == "--json");
    let seconds: f64 = arg("--seconds").map(|s| s.parse()).transpose()?.unwrap_or(5.0);
    let rate_hz: f64 = arg("--rate-hz").map(|s| s.parse()).transpose()?.unwrap_or(1000.0);
    std::env::set_var("IOX2_LOG_LEVEL", "Error");
    let prefix = format!("hqt_hal_bench_{}", std::process::id());
    let robot = FakeRobot::start(0, true)?;
    let cfg = HalConfig { rate_hz, robot_addr: robot.addr().to_string(), local_addr: "127.0.0.1:0".into(), ..Default::default() };

    // The feeder: a tracker stand-in publishing at the loop rate.
    let feeder_prefix = prefix.clone();
    let feeder = std::thread::spawn(move || -> Result<(), String> {
        let bus = Bus::new(&feeder_prefix, "bench_feeder").map_err(|e| e.to_string())?;
        let mut publisher = bus.publisher::<LowCmd>().map_err(|e| e.to_string())?;
        let mut timer = PeriodicTimer::new((1e9 / rate_hz) as u64);
        while !shutdown_requested() {
            publisher
                .publish_with(|c| {
                    for (i, m) in c.motors.iter_mut().enumerate() {
                        m.q = robot::STAND_POSE[i];
                        m.kp = 20.0;
                        m.kd = 0.5;
                        m.motor_mode = robot::wire::MODE_SERVO;
                    }
                })
                .map_err(|e| e.to_string())?;
            timer.wait();
        }
        Ok(())
    });
    let stopper = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs_f64(seconds));
        request_shutdown();
    });
    let report = hal::runtime::run(&cfg, &prefix, |_| {})?;
    stopper.join().ok();
    feeder.join().map_err(|_| "feeder panicked")??;

    let log = robot.log();
    robot.stop();
    let period_us = 1e6 / rate_hz;
    // Steady state only: forwarded commands (skips start-up and the shutdown tail).
    let times: Vec<_> = log.iter().filter(|r| r.kind == CommandKind::Active).map(|r| r.at).collect();
    let mut dev: Vec<f64> = times.windows(2).map(|w| ((w[1] - w[0]).as_secs_f64() * 1e6 - period_us).abs()).collect();
    robot::stats::sort(&mut dev);
    let (p50, p99, p999, max) = (percentile(&dev, 0.5), percentile(&dev, 0.99), percentile(&dev, 0.999), dev.last().copied().unwrap_or(0.0));
    let l = report.lateness;
    let c = report.counters;
    println!("hal loop at {rate_hz} Hz for {seconds} s against the fake robot (127.0.0.1), feeder at the same rate");
    println!("  cycles {}  forwarded {}  states published {}  bad datagrams {}", c.cycles, c.forward_cycles, c.states_published, c.rejected_datagrams());
    println!("  hal timer wake-up lateness  p50 {:.0} µs  p99 {:.0} µs  p99.9 {:.0} µs  max {:.0} µs", l.p50_us, l.p99_us, l.p999_us, l.max_us);
    println!("  robot-side |period − {period_us:.0} µs|  p50 {p50:.1} µs  p99 {p99:.1} µs  p99.9 {p999:.1} µs  max {max:.1} µs  ({} intervals)", dev.len());
    if json {
        let j = serde_json::json!({
            "benchmark": "hal_loop_jitter", "rate_hz": rate_hz, "seconds": seconds,
            "cycles": c.cycles, "forward_cycles": c.forward_cycles, "states_published": c.states_published,
            "lateness_p50_us": l.p50_us, "lateness_p99_us": l.p99_us, "lateness_p999_us": l.p999_us, "lateness_max_us": l.max_us,
            "robot_period_dev_p50_us": p50, "robot_period_dev_p99_us": p99, "robot_period_dev_p999_us": p999, "robot_period_dev_max_us": max,
        });
        println!("{j}");
    }
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(())
}
