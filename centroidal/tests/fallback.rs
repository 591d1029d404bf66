//! A singular or infeasible QP is an error, never a panic or NaN; the controller then holds the
//! last forces for `hold_s` and stands after.

use centroidal::qp::DenseQp;
use centroidal::{Command, ControlError, Locomotion, PlannerKind, Settings};
use sim::{MotorCommand, MotorTarget, SimParams, Simulator};

fn to_sim(c: &Command) -> MotorCommand {
    let mut m = MotorCommand::ZERO;
    for i in 0..12 {
        m.motors[i] = MotorTarget { q: c.q[i], dq: c.dq[i], tau: c.tau[i], kp: c.kp[i], kd: c.kd[i] };
    }
    m
}

#[test]
fn infeasible_and_non_finite_qps_are_errors() {
    let mut qp = DenseQp::new(2, 4);
    // x₀ ≤ −1 and x₀ ≥ 1.
    qp.reset(2, 2).unwrap();
    qp.h[(0, 0)] = 1.0;
    qp.h[(1, 1)] = 1.0;
    qp.c[(0, 0)] = 1.0;
    qp.d[0] = -1.0;
    qp.c[(1, 0)] = -1.0;
    qp.d[1] = -1.0;
    assert_eq!(qp.solve(), Err(ControlError::Infeasible));
    // A NaN in the Hessian is refused before the solver sees it.
    qp.reset(2, 2).unwrap();
    qp.h[(0, 0)] = f64::NAN;
    assert_eq!(qp.solve(), Err(ControlError::NonFiniteData));
    // Too large for the buffers.
    assert!(matches!(qp.reset(3, 1), Err(ControlError::QpTooLarge { .. })));
    // A feasible one solves, and the singular direction (H = 0 in x₁) is held by the bounds.
    qp.reset(2, 4).unwrap();
    qp.h[(0, 0)] = 2.0;
    qp.g[0] = -2.0;
    qp.g[1] = -1.0;
    for (k, (j, sgn)) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)].into_iter().enumerate() {
        qp.c[(k, j)] = sgn;
        qp.d[k] = 3.0;
    }
    qp.solve().unwrap();
    assert!((qp.x[0] - 1.0).abs() < 1e-6 && (qp.x[1] - 3.0).abs() < 1e-6, "{}", qp.x);
}

fn standing_controller(planner: PlannerKind) -> (Simulator, sim::SimState, Locomotion) {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let state = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let mut s = Settings::for_planner(planner);
    s.gait.start_s = 100.0; // stand only
    (sim, state, Locomotion::new(s).unwrap())
}

#[test]
fn failed_solves_hold_the_last_forces_then_stand() {
    for planner in [PlannerKind::InstantQp, PlannerKind::ConvexMpc] {
        let (mut sim, mut state, mut ctl) = standing_controller(planner);
        let dt = sim.params().dt;
        let mut mask = state.contact_mask;
        let mut t = 0.0;
        for _ in 0..100 {
            let c = ctl.step(t, &state.q, &state.v, mask);
            assert!(!c.fallback && c.is_finite());
            mask = sim.step(&mut state, &to_sim(&c)).unwrap().contact_mask;
            t += dt;
        }
        let held = ctl.forces;
        let total: f64 = held.iter().map(|f| f.z).sum();
        assert!((total - 12.8 * 9.81).abs() < 15.0, "{planner:?}: standing forces sum to {total}");
        // Make every further solve infeasible: f_min above f_max.
        ctl.iqp.s.f_min = 500.0;
        ctl.mpc.s.f_min = 500.0;
        let hold = ctl.s.hold_s;
        let mut stood_at = None;
        for k in 0..300 {
            let c = ctl.step(t, &state.q, &state.v, mask);
            assert!(c.is_finite(), "{planner:?}: non-finite command");
            if c.fallback {
                stood_at.get_or_insert(k);
                assert_eq!(c, Command::stand());
            } else {
                // Held forces: the body barely moves, so they stay within a newton of the last good ones.
                for i in 0..4 {
                    assert!((ctl.forces[i] - held[i]).norm() < 1.0, "{planner:?}: forces not held at tick {k}");
                }
            }
            mask = sim.step(&mut state, &to_sim(&c)).unwrap().contact_mask;
            t += dt;
        }
        assert!(ctl.stats.failures > 0 && ctl.stats.fallback, "{planner:?}");
        let k = stood_at.expect("never stood") as f64 * dt;
        // MPC fails at its next solve (≤ 25 ms later), the QP at once; both hold for hold_s.
        assert!(k >= hold - 1e-9 && k <= hold + 0.03, "{planner:?}: stood after {k} s");
        assert_eq!(ctl.last_error, Some(ControlError::Infeasible));
        let p = state.base_position();
        assert!(p.z > 0.2, "{planner:?}: sagged to {}", p.z);
    }
}

#[test]
fn a_non_finite_state_stands_without_nan() {
    let (_sim, state, mut ctl) = standing_controller(PlannerKind::InstantQp);
    let mut q = state.q.clone();
    q[2] = f64::NAN;
    let c = ctl.step(0.0, &q, &state.v, 0b1111);
    assert!(c.is_finite() && c.fallback);
    // Latched: a good state afterwards still stands.
    assert!(ctl.step(0.001, &state.q, &state.v, 0b1111).fallback);
}
