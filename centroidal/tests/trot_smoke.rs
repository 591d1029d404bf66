//! Both controllers stand 0.5 s and trot 1.5 s on the simulator without falling, without the
//! fallback, and move forward (the full 10 s runs and pushes are the `trot` example's job).

use centroidal::{Command, Locomotion, PlannerKind, Settings};
use sim::{MotorCommand, MotorTarget, SimParams, Simulator};

fn to_sim(c: &Command) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..12 {
        m.motors[i] = MotorTarget { q: c.q[i], dq: c.dq[i], tau: c.tau[i], kp: c.kp[i], kd: c.kd[i] };
    }
    m
}

#[test]
fn both_planners_trot_two_seconds() {
    for planner in [PlannerKind::ConvexMpc, PlannerKind::InstantQp] {
        let mut sim = Simulator::a1(SimParams::default()).unwrap();
        let mut state = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
        let mut ctl = Locomotion::new(Settings::for_planner(planner)).unwrap();
        let x0 = state.q[0];
        let mut mask = state.contact_mask;
        let mut swung = [false; 4];
        for k in 0..2000 {
            let c = ctl.step(k as f64 * 0.001, &state.q, &state.v, mask);
            assert!(!c.fallback && c.is_finite(), "{planner:?} at tick {k}: {:?}", ctl.last_error);
            mask = sim.step(&mut state, &to_sim(&c)).unwrap().contact_mask;
            for (i, s) in swung.iter_mut().enumerate() {
                *s |= mask >> i & 1 == 0;
            }
            let r = state.base_rotation();
            let p = state.base_position();
            assert!(!robot::fall::fell(&[p.x, p.y, p.z], &[r.i, r.j, r.k, r.w], 0.0), "{planner:?} fell at tick {k}");
        }
        // By 2 s the command has covered 0.1 m of ramp (0.5-1.5 s at 0.2 m/s²) plus 0.5 s at
        // 0.2 m/s: 0.2 m. The body lags the reference by a few centimetres.
        let dx = state.q[0] - x0;
        assert!(dx > 0.12 && dx < 0.26, "{planner:?} moved {dx} m");
        assert!(swung.iter().all(|&s| s), "{planner:?}: every foot lifts");
        assert_eq!(ctl.stats.failures, 0);
    }
}
