//! Demo publisher of the default stack: `LowState` at a fixed rate, then the scenario's end.

use clap::Parser;
use msgs::process::{init, shutdown_requested, CommonArgs, PeriodicTimer};
use msgs::{Bus, LowState, ScenarioEvent, ScenarioEventKind, StateSource};
use tracing::info;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Samples to publish before ending the scenario.
    #[arg(long, default_value_t = 3000)]
    count: u64,
    /// Publishing rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate_hz: f64,
}

fn main() {
    let a = Args::parse();
    let ctx = init("demo_talker", &a.common);
    let bus = Bus::new(&ctx.prefix, "demo_talker").expect("bus");
    let mut state = bus.publisher::<LowState>().expect("LowState publisher");
    let mut events = bus.publisher::<ScenarioEvent>().expect("ScenarioEvent publisher");
    let period_ns = (1e9 / a.rate_hz) as u64;
    let mut timer = PeriodicTimer::new(period_ns);
    info!(count = a.count, rate_hz = a.rate_hz, "publishing");
    let mut sent = 0;
    while sent < a.count && !shutdown_requested() {
        timer.wait();
        let t = sent * period_ns;
        state
            .publish_with(|s| {
                s.robot_time_ns = t;
                s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
                s.imu.accelerometer = [0.0, 0.0, 9.81];
                s.source = StateSource::Simulation as u8;
                for (i, m) in s.motors.iter_mut().enumerate() {
                    m.q = robot::STAND_POSE[i];
                }
            })
            .expect("publish");
        sent += 1;
    }
    events
        .publish_with(|e| {
            e.kind = ScenarioEventKind::End as u8;
            e.robot_time_ns = sent * period_ns;
            e.value = 1.0;
        })
        .expect("publish end");
    info!(sent, "scenario end published");
    println!("HILQR_SUMMARY {{\"sent\":{sent}}}");
}
