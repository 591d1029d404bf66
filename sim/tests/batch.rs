//! Batch rollouts equal a sequential run bit for bit, on one and on two threads, and a rollout
//! equals stepping the simulator by hand (knots, masks, mean forces, contact events).

use std::sync::Arc;

use sim::{BatchRollout, ContactEventKind, MotorCommand, PolicyInput, RolloutSpec, SimParams, Simulator};

fn policy(input: &PolicyInput<'_>, cmd: &mut MotorCommand) {
    // A different PD target per rollout and a feed-forward that depends on state and knot.
    let alpha = 0.05 * input.rollout as f64;
    *cmd = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    for (i, m) in cmd.motors.iter_mut().enumerate() {
        m.q += alpha * if i % 3 == 1 { 1.0 } else { -0.5 };
        m.tau = 0.3 * (input.knot as f64 * 0.1).sin() - 0.2 * input.state.v[6 + i] + 0.1 * input.contact_mask.count_ones() as f64;
    }
}

fn batch(knots: usize) -> (BatchRollout, sim::SimState) {
    let params = SimParams::default();
    let model = Arc::new(dynamics::Model::a1().unwrap());
    let mut sim = Simulator::new(model.clone(), params).unwrap();
    // Start in the air so rollouts land: touchdown events.
    let start = sim.stand_state(&robot::STAND_POSE, 0.02).unwrap();
    let spec = RolloutSpec { knots, knot_dt: 0.01, substeps: 10 };
    (BatchRollout::new(model, &params, spec, 8, 32).unwrap(), start)
}

#[test]
fn batch_equals_sequential_bit_for_bit_on_one_and_two_threads() {
    let (mut b, start) = batch(30);
    b.run_sequential(&start, 8, &policy).unwrap();
    let sequential: Vec<_> = (0..8).map(|i| b.rollout(i).clone()).collect();
    assert!(sequential[0].events.iter().any(|e| e.kind == ContactEventKind::Touchdown));
    assert!(sequential[1] != sequential[2], "policies differ, so rollouts must");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        b.run(&pool, &start, 8, &policy).unwrap();
        for (i, seq) in sequential.iter().enumerate() {
            let par = b.rollout(i);
            let bits = |r: &sim::Rollout| -> Vec<u64> {
                r.q.iter().flat_map(|q| q.iter().copied()).chain(r.v.iter().flat_map(|v| v.iter().copied()))
                    .chain(r.mean_contact_force.iter().flat_map(|f| f.iter().flat_map(|x| x.iter().copied())))
                    .map(f64::to_bits).collect()
            };
            assert_eq!(bits(par), bits(seq), "rollout {i} on {threads} threads");
            assert_eq!(par, seq, "rollout {i} on {threads} threads (masks, events)");
        }
    }
}

#[test]
fn a_rollout_equals_stepping_the_simulator_by_hand() {
    let (mut b, start) = batch(20);
    b.run_sequential(&start, 3, &policy).unwrap();
    let r = b.rollout(2);
    let mut sim = Simulator::a1(SimParams { dt: 0.01 / 10.0, ..SimParams::default() }).unwrap();
    let mut s = start.clone();
    let mut events = 0;
    for knot in 0..20 {
        assert_eq!(r.q[knot].as_slice(), s.q.as_slice(), "knot {knot}");
        assert_eq!(r.contact_mask[knot], s.contact_mask);
        let mut mean = [nalgebra::Vector3::zeros(); 4];
        for sub in 0..10 {
            let mut cmd = MotorCommand::ZERO;
            policy(&PolicyInput { rollout: 2, knot, substep: knot * 10 + sub, state: &s, contact_mask: s.contact_mask, previous_knot_force: None }, &mut cmd);
            let before = s.contact_mask;
            let rep = sim.step(&mut s, &cmd).unwrap();
            for (m, f) in mean.iter_mut().zip(rep.contact_force.iter()) {
                *m += f / 10.0;
            }
            let changed = before ^ s.contact_mask;
            for f in 0..4 {
                if changed >> f & 1 == 1 {
                    let e = &r.events[events];
                    assert_eq!((e.substep, e.foot), (knot * 10 + sub, f));
                    assert_eq!(e.v_plus.as_slice(), s.v.as_slice());
                    events += 1;
                }
            }
        }
        for (got, want) in r.mean_contact_force[knot].iter().zip(mean.iter()) {
            assert!((got - want).norm() <= 1e-9 * (1.0 + want.norm()));
        }
    }
    assert_eq!(r.q[20].as_slice(), s.q.as_slice());
    assert_eq!(events, r.events.len());
    assert!(events >= 4, "all four feet touch down: {events} events");
}


#[test]
fn a_single_workspace_with_a_stateful_policy_equals_the_batch() {
    let (mut b, start) = batch(15);
    b.run_sequential(&start, 2, &policy).unwrap();
    let model = Arc::new(dynamics::Model::a1().unwrap());
    let mut ws = sim::RolloutWorkspace::new(model, &SimParams::default(), *b.spec(), 32).unwrap();
    let mut calls = 0usize;
    let mut counting = |i: &PolicyInput<'_>, c: &mut MotorCommand| {
        calls += 1;
        policy(i, c)
    };
    let r = ws.run(1, &start, &mut counting).unwrap();
    assert_eq!(r, b.rollout(1));
    assert_eq!(calls, 15 * 10, "the policy is evaluated at every substep");
    // The knot interval can change per call (hilqr's RolloutSpec carries it).
    ws.set_knot_dt(0.02).unwrap();
    let spec = RolloutSpec { knot_dt: 0.02, ..*b.spec() };
    let mut fresh = sim::RolloutWorkspace::new(Arc::new(dynamics::Model::a1().unwrap()), &SimParams::default(), spec, 32).unwrap();
    let changed = ws.run(1, &start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| policy(i, c)).unwrap().clone();
    assert_eq!(&changed, fresh.run(1, &start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| policy(i, c)).unwrap());
    assert!(changed != *b.rollout(1));
}

#[test]
fn run_until_stops_where_the_policy_asks_and_reports_the_previous_knots_force() {
    let (mut b, start) = batch(15);
    b.run_sequential(&start, 2, &policy).unwrap();
    let full = b.rollout(1).clone();
    let model = Arc::new(dynamics::Model::a1().unwrap());
    let mut ws = sim::RolloutWorkspace::new(model, &SimParams::default(), *b.spec(), 32).unwrap();
    let (mut calls, mut seen) = (0usize, 0usize);
    let r = ws
        .run_until(1, &start, &mut |i: &PolicyInput<'_>, c: &mut MotorCommand| {
            match i.previous_knot_force {
                Some(f) => {
                    assert_eq!(i.substep % 10, 0);
                    assert_eq!(f, &full.mean_contact_force[i.knot - 1], "knot {}", i.knot);
                    seen += 1;
                }
                None => assert!(i.knot == 0 || i.substep % 10 != 0),
            }
            if i.knot == 6 {
                return std::ops::ControlFlow::Break(());
            }
            calls += 1;
            policy(i, c);
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(r.fault, Some(sim::RolloutFault::Stopped { substep: 60 }));
    assert_eq!(calls, 60, "nothing is evaluated after the stop");
    assert_eq!(seen, 6, "knots 1-6 (the stop call too) saw their predecessor's force");
    assert_eq!(&r.q[..7], &full.q[..7], "the knots before the stop are the full rollout's");
    assert_eq!(r.q[15], r.q[6], "the rest repeat the last state");
}
