//! `sim_commander`: a minimal controller for tests and demos. It answers every LowState with a
//! PD stand command (Unitree's stance gains, `robot::STAND_POSE`) that carries the state's
//! robot time, so a lock-step `sim_bridge` advances. `--invalid-every N` makes every N-th command
//! invalid (a NaN feed-forward torque) to exercise the bridge's rejection path;
//! `--first-answer-delay-ms D` holds the first answer D ms, like a controller still setting up.

use std::time::Duration;

use clap::Parser;
use msgs::process::{init, shutdown_requested, CommonArgs};
use msgs::{Bus, LowCmd, LowState};
use tracing::info;

#[derive(Parser)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Make every N-th command invalid (0: never).
    #[arg(long, default_value_t = 0)]
    invalid_every: u64,
    /// Hold the answer to the first LowState this long, ms (a controller still setting up).
    #[arg(long, default_value_t = 0)]
    first_answer_delay_ms: u64,
}

fn main() {
    let args = Args::parse();
    let ctx = init("sim_commander", &args.common);
    let bus = Bus::new(&ctx.prefix, "sim_commander").expect("bus");
    let mut states = bus.subscriber::<LowState>(8).expect("LowState subscriber");
    let mut commands = bus.publisher::<LowCmd>().expect("LowCmd publisher");
    info!("answering LowState with a PD stand");
    let mut sent = 0u64;
    while !shutdown_requested() {
        let _ = states.wait(Duration::from_millis(5));
        let Ok(Some(state)) = states.latest() else { continue };
        let (t, seq) = (state.robot_time_ns, state.header.seq);
        drop(state);
        if sent == 0 {
            std::thread::sleep(Duration::from_millis(args.first_answer_delay_ms));
        }
        sent += 1;
        let poison = args.invalid_every > 0 && sent.is_multiple_of(args.invalid_every);
        commands
            .publish_with(|c| {
                for (i, m) in c.motors.iter_mut().enumerate() {
                    m.q = robot::STAND_POSE[i];
                    m.kp = robot::STANCE_KP[i % 3];
                    m.kd = robot::STANCE_KD[i % 3];
                    m.motor_mode = robot::wire::MODE_SERVO;
                }
                if poison {
                    c.motors[0].tau = f64::NAN;
                }
                c.robot_time_ns = t;
                c.estimated_state_seq = seq;
            })
            .expect("publish LowCmd");
    }
}
