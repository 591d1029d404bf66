//! Test program: publishes a known sequence on every topic (sample i carries i in its fields),
//! at `--rate-hz`, with one Trajectory every 10th step. Used by record's round-trip tests.

use clap::Parser;
use msgs::process::PeriodicTimer;
use msgs::*;

#[derive(Parser)]
struct Args {
    #[arg(long)]
    prefix: String,
    #[arg(long, default_value_t = 200)]
    count: u64,
    #[arg(long, default_value_t = 500.0)]
    rate_hz: f64,
}

fn main() {
    let a = Args::parse();
    let bus = Bus::new(&a.prefix, "feeder").expect("bus");
    let mut ls = bus.publisher::<LowState>().expect("pub");
    let mut lc = bus.publisher::<LowCmd>().expect("pub");
    let mut es = bus.publisher::<EstimatedState>().expect("pub");
    let mut gt = bus.publisher::<GroundTruth>().expect("pub");
    let mut tr = bus.publisher::<Trajectory>().expect("pub");
    let mut st = bus.publisher::<LoopStats>().expect("pub");
    let mut ev = bus.publisher::<ScenarioEvent>().expect("pub");
    let mut op = bus.publisher::<OperatorCommand>().expect("pub");
    std::thread::sleep(std::time::Duration::from_millis(300));
    let mut timer = PeriodicTimer::new((1e9 / a.rate_hz) as u64);
    for i in 0..a.count {
        timer.wait();
        let x = i as f64;
        ls.publish_with(|s| {
            s.robot_time_ns = i * 2_000_000;
            s.imu.quaternion_xyzw = [0.0, 0.0, 0.0, 1.0];
            s.motors[0].q = x;
            s.motors[11].tau_est = -x;
            s.foot_force[2] = 10.0 * x;
            s.source = StateSource::Simulation as u8;
        })
        .expect("publish");
        lc.publish_with(|c| {
            c.motors[5].tau = x;
            c.motors[5].kp = 20.0;
            c.estimated_state_seq = i;
        })
        .expect("publish");
        es.publish_with(|s| {
            s.base_orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
            s.base_position = [x, 0.0, 0.3];
            s.robot_time_ns = i * 2_000_000;
            s.contact_mask = (i % 16) as u8;
        })
        .expect("publish");
        gt.publish_with(|g| {
            g.state.base_orientation_xyzw = [0.0, 0.0, 0.0, 1.0];
            g.state.base_position = [x, 1.0, 0.3];
            g.state.robot_time_ns = i * 2_000_000;
        })
        .expect("publish");
        if i % 10 == 0 {
            tr.publish_with(|t| {
                t.trajectory_id = i + 1;
                t.knot_count = 8;
                t.knot_dt = 0.02;
                for k in 0..8 {
                    t.knots[k].q[6] = 1.0;
                    t.knots[k].k[k] = x;
                }
            })
            .expect("publish");
        }
        st.publish_with(|s| {
            s.set_process_name("feeder");
            s.iterations = i;
            s.jitter_p99_us = x;
        })
        .expect("publish");
        ev.publish_with(|e| {
            e.kind = ScenarioEventKind::Push as u8;
            e.vector = [0.0, x, 0.0];
        })
        .expect("publish");
        op.publish_with(|o| o.mode = OperatorMode::Stand as u8).expect("publish");
    }
}
