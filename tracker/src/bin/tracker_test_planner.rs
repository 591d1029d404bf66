//! Test planner: publishes a body-sway Trajectory (re-planned every 50 ms of robot time from the
//! newest estimate) for `--sway-s` seconds of robot time, then for `--then-s` more either stops
//! (`--then stop`: the tracker must fall back to standing) or publishes corrupted plans
//! (`--then corrupt`: NaN in a gain; the tracker must reject them and keep the last good one).
//! Everything is timed in robot time, so it works against a lock-step simulator running faster or
//! slower than the wall clock. Prints a JSON line at the end.

use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use msgs::{Bus, EstimatedState, Trajectory};
use tracker::sway::SwayPlanner;
use tracker::{StandConfig, StandPlanner};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Then {
    Stop,
    Corrupt,
}

#[derive(Parser)]
struct Args {
    #[arg(long)]
    prefix: String,
    #[arg(long, default_value_t = 0.02)]
    amplitude: f64,
    #[arg(long, default_value_t = 2.0)]
    period_s: f64,
    #[arg(long, default_value_t = 4.0)]
    sway_s: f64,
    #[arg(long, value_enum, default_value = "stop")]
    then: Then,
    #[arg(long, default_value_t = 1.0)]
    then_s: f64,
    /// Tracker-style TOML whose `[stand]` table sets the gains put into the plans.
    #[arg(long)]
    config: Option<std::path::PathBuf>,
}

#[derive(serde::Deserialize, Default)]
#[serde(default, rename_all = "kebab-case")]
struct GainFile {
    stand: StandConfig,
}

fn main() {
    let a = Args::parse();
    let bus = Bus::new(&a.prefix, "test_planner").expect("bus");
    let mut est = bus.subscriber::<EstimatedState>(4).expect("sub");
    let mut plans = bus.publisher::<Trajectory>().expect("pub");
    // Anchor at the robot's first estimate.
    let start = Instant::now();
    let first = loop {
        let _ = est.wait(Duration::from_millis(50));
        if let Some(e) = est.latest().expect("receive") {
            break *e;
        }
        assert!(start.elapsed() < Duration::from_secs(20), "no EstimatedState");
    };
    let yaw = robot::attitude::yaw(&first.base_orientation_xyzw);
    let cfg = match &a.config {
        Some(p) => toml::from_str::<GainFile>(&std::fs::read_to_string(p).expect("read config")).expect("config").stand,
        None => StandConfig::default(),
    };
    let stand = StandPlanner::new(&cfg).expect("stand").anchored(first.base_position[0], first.base_position[1], yaw);
    let mut sway = SwayPlanner::new(stand).expect("sway");
    // The sway starts (at rest, amplitude ramping in) with the first plan.
    let phase0 = first.robot_time_ns;
    let (mut sent, mut corrupt_sent, mut id) = (0u64, 0u64, 0u64);
    let mut latest_t = first.robot_time_ns;
    let mut last_plan_t: Option<u64> = None;
    let mut last_progress = Instant::now();
    loop {
        let _ = est.wait(Duration::from_millis(5));
        if let Some(e) = est.latest().expect("receive") {
            latest_t = e.robot_time_ns;
            last_progress = Instant::now();
        }
        if last_progress.elapsed() > Duration::from_secs(5) {
            break; // the robot stopped
        }
        let elapsed = (latest_t - phase0) as f64 * 1e-9;
        if elapsed > a.sway_s + a.then_s {
            break;
        }
        if last_plan_t.is_some_and(|t| latest_t < t + 50_000_000) {
            continue;
        }
        last_plan_t = Some(latest_t);
        let corrupt = elapsed > a.sway_s;
        if corrupt && a.then == Then::Stop {
            continue;
        }
        id += 1;
        plans
            .publish_with(|t| {
                sway.fill(t, latest_t, phase0, a.amplitude, a.period_s, 64, 0.02, id);
                if corrupt {
                    t.knots[3].k[100] = f64::NAN;
                }
            })
            .expect("publish");
        if corrupt {
            corrupt_sent += 1;
        } else {
            sent += 1;
        }
    }
    println!(
        "{{\"sent\":{sent},\"corrupt_sent\":{corrupt_sent},\"last_good_id\":{},\"phase0_ns\":{phase0},\"anchor_y\":{},\"amplitude\":{},\"period_s\":{}}}",
        id - corrupt_sent,
        first.base_position[1],
        a.amplitude,
        a.period_s
    );
}
