//! A HiLQR iterate packed as a `Trajectory` round-trips: knots (q, v, u, K in the SDK chart),
//! modes and forces, one transition record per event with the masks before and after it, and
//! the reference extensions at the knots the tracker reads them; every plan passes the
//! subscribers' validation.

use dynamics::StanceSet;
use hilqr::solver::{Extensions, ImprovedIterate, ReferenceSource};
use hilqr::HybridSystem;
use msgs::{Trajectory, Validate, EXTENSION_KNOTS, SCHEMA_VERSION};
use planner::{MpcSettings, ProblemSettings, Mpc, A1};
use planner_process::{PlanMeta, PlanPacker};
use robot::{NDX, NQ, NUM_MOTORS, NX};
use std::sync::{Arc, Mutex};

fn meta(final_plan: bool) -> PlanMeta {
    PlanMeta { trajectory_id: 7, t0_robot_ns: 2_000_000_000, estimated_state_seq: 3, iteration: 2, converged: false, final_plan, solve_start_ns: 1, solve_duration_ns: 2 }
}

fn sdk(a1: &A1, x: &dynamics::chart::State) -> [f64; NX] {
    let (q, v) = a1.chart().state_from_model(x);
    let mut o = [0.0; NX];
    o[..NQ].copy_from_slice(&q);
    o[NQ..].copy_from_slice(&v);
    o
}

#[test]
fn a_solved_plan_with_contact_changes_round_trips_through_the_message() {
    let a1 = A1::a1().unwrap();
    let problem = ProblemSettings { horizon: 30, max_iterations: 2, ..ProblemSettings::default() };
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let mut mpc = Mpc::new(&a1, MpcSettings { problem, budget: None, settle_start: true, lead_knots: 0 }, Some(pool)).unwrap();
    // Intermediate iterates are packed in the callback, as the process does.
    let integ = mpc.problem.solver.settings.integrator;
    let segs = mpc.problem.solver.settings.max_segments;
    let seen = Arc::new(Mutex::new((PlanPacker::new(&a1, integ, 30, segs), Trajectory::new_boxed(), 0usize)));
    let hook = Arc::clone(&seen);
    mpc.problem.solver.set_iterate_callback(Some(Box::new(move |it: &ImprovedIterate<'_, StanceSet, NX, NDX, NUM_MOTORS>| {
        let mut g = hook.lock().unwrap();
        let (packer, buf, count) = &mut *g;
        let gk = |k: usize| it.rollout.gain_knots[k];
        packer.pack(buf, it.trajectory, it.gains, it.rollout, &gk, &meta(false)).unwrap();
        buf.header.schema_version = SCHEMA_VERSION;
        buf.validate().unwrap();
        for k in 0..it.trajectory.horizon() {
            assert_eq!(a1_gain(&buf.knots[k].k), it.gains.K[it.rollout.gain_knots[k]], "intermediate knot {k}: the gains its rollout applied");
        }
        *count += 1;
    })));
    // A 1 m/s lateral start: feet slip and lift, so the plan has events.
    let mut x0 = mpc.problem.stand.x;
    x0[NQ + 1] = 1.0;
    let report = mpc.solve(2.0, &x0, StanceSet::ALL4).unwrap();
    assert!(seen.lock().unwrap().2 > 0, "some iterate improved: {report:?}");

    let solver = &mpc.problem.solver;
    let traj = solver.trajectory();
    let events: Vec<_> = traj.all_events().map(|(k, e)| (k, *e)).collect();
    assert!(events.len() >= 2, "the test needs contact changes: {} events", events.len());
    let mut packer = PlanPacker::new(&a1, integ, 30, segs);
    let mut out = Trajectory::new_boxed();
    let gk = |k: usize| solver.tracking_gain_knot(k);
    packer.pack(&mut out, traj, solver.gains(), solver.reference_rollout(), &gk, &meta(true)).unwrap();
    out.header.schema_version = SCHEMA_VERSION;
    out.validate().unwrap();

    // Header.
    assert_eq!((out.trajectory_id, out.t0_robot_ns, out.final_plan, out.knot_count), (7, 2_000_000_000, 1, 30));
    assert_eq!(out.knot_dt, 0.01);
    assert_eq!(out.cost, traj.cost);
    // Knots.
    let chart = a1.chart();
    for (k, kn) in out.knots().iter().enumerate() {
        let x = chart.state_to_model(&kn.q, &kn.v);
        assert!((x - traj.xs[k]).norm() < 1e-12, "knot {k} state");
        assert!((chart.input_to_model(&kn.u) - traj.us[k]).norm() < 1e-12, "knot {k} input");
        assert_eq!(chart.gain_to_model(&kn.k), solver.gains().K[solver.tracking_gain_knot(k)], "knot {k} gain");
        assert_eq!(kn.contact_mask as u32, traj.modes[k].0, "knot {k} mask");
        let f = solver.reference_rollout().contact_force(k);
        for leg in 0..4 {
            assert_eq!(kn.grf[leg], [f[3 * leg], f[3 * leg + 1], f[3 * leg + 2]], "knot {k} leg {leg} force");
        }
    }
    // Transition records: one per event, in order, masks chained.
    assert_eq!(out.transition_count as usize, events.len().min(msgs::MAX_TRANSITIONS));
    let mut mask = traj.modes[0].0 as u8;
    for (i, tr) in out.transitions().iter().enumerate() {
        let (k, e) = events[i];
        assert_eq!(tr.knot_index as usize, k);
        assert_eq!(tr.mask_before, mask, "record {i}: its 'before' is the previous 'after'");
        assert_eq!((tr.mask_before, tr.mask_after), (e.from.0 as u8, e.to.0 as u8));
        mask = tr.mask_after;
        assert!(tr.time_s >= k as f64 * 0.01 - 1e-12 && tr.time_s <= (k + 1) as f64 * 0.01 + 1e-12, "record {i}: time {} in knot {k}", tr.time_s);
        assert_eq!(tr.x_minus, sdk(&a1, &e.x_minus));
        assert_eq!(tr.x_plus, sdk(&a1, &e.x_plus));
    }
    // Extensions: the pre-event segment forward at knots e+1+m, the post-event one backward at
    // knots e−m, as hilqr's own extension rule computes them.
    let mut ext = Extensions::new(segs, 30);
    assert!(ext.rebuild(traj));
    let mut data = a1.create_data();
    for (i, tr) in out.transitions().iter().enumerate() {
        let k = tr.knot_index as usize;
        for m in 0..EXTENSION_KNOTS {
            let f = ext.state(&a1, &mut data, &integ, traj, ReferenceSource::Forward(i), k + 1 + m);
            assert_eq!(tr.forward_extension[m], sdk(&a1, &f), "record {i} forward {m}");
            if m <= k {
                let b = ext.state(&a1, &mut data, &integ, traj, ReferenceSource::Backward(i + 1), k - m);
                assert_eq!(tr.backward_extension[m], sdk(&a1, &b), "record {i} backward {m}");
            }
        }
        // Both start at the event: within one knot of flow of x⁻ and x⁺.
        let near = |a: &[f64; NX], b: &[f64; NX]| (0..3).map(|j| (a[j] - b[j]).powi(2)).sum::<f64>().sqrt();
        assert!(near(&tr.forward_extension[0], &tr.x_minus) < 0.05, "record {i}: forward extension starts at x⁻");
        assert!(near(&tr.backward_extension[0], &tr.x_plus) < 0.05, "record {i}: backward extension ends at x⁺");
    }
}

fn a1_gain(k: &[f64; msgs::GAIN_LEN]) -> nalgebra::SMatrix<f64, NUM_MOTORS, NDX> {
    A1::a1().unwrap().chart().gain_to_model(k)
}
