//! HiLQR MPC on the recorded trot (issue 17): each solve compares with the gait's knots at its
//! own time — the gait's clock starts at the first solve — so a solve 0.8 s in, from the gait's
//! state there (FR and RL in swing), plans the gait's next knots, not a stand.

use dynamics::StanceSet;
use planner::{Gait, Mpc, MpcSettings, ProblemSettings, A1};
use std::path::Path;
use std::sync::Arc;

fn trot() -> Gait {
    planner_process::gait::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../gait_reference/refs/trot_0p2.json"), 0.01).unwrap()
}

#[test]
fn a_solve_follows_the_gait_at_its_own_time() {
    let a1 = A1::a1().unwrap();
    let gait = trot();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let problem = ProblemSettings { max_iterations: 2, ..ProblemSettings::default() };
    let mut mpc = Mpc::gait(&a1, MpcSettings { problem, budget: None, settle_start: true, lead_knots: 0 }, &gait, Some(pool)).unwrap();
    let state = |k: usize| planner::gait::knot_state(&a1, &gait.knots[k]);
    let mode = |k: usize| StanceSet::from_mask(u32::from(gait.knots[k].mask));
    // The gait clock starts here, at robot time 3 s.
    mpc.solve(3.0, &state(0), mode(0)).unwrap();
    assert_eq!(mpc.problem.offset(), 0);
    let k0 = 80;
    assert_eq!(gait.knots[k0].mask.count_ones(), 2, "knot 80 is mid-swing of a trot");
    let r = mpc.solve(3.0 + k0 as f64 * 0.01, &state(k0), mode(k0)).unwrap();
    assert_eq!(mpc.problem.offset(), k0);
    // Measured (dev profile, 2026-12-21): cost 11.5 → 1.86 in 2 iterations; compared with the
    // gait's first knots instead (the stand before it starts walking) the same solve ends at 108.
    assert!(r.cost < 5.0, "cost {} (first iterate {})", r.cost, r.history[0].cost);
    let plan = mpc.problem.solver.trajectory();
    // 0.15 s ahead (a touchdown and a liftoff later) the plan is where the gait is.
    let m = 15;
    let (x, g) = (plan.xs[m], state(k0 + m));
    let base = ((x[0] - g[0]).powi(2) + (x[1] - g[1]).powi(2) + (x[2] - g[2]).powi(2)).sqrt();
    assert!(base < 0.02, "base {base} m from the gait's knot {}", k0 + m);
    assert_eq!(plan.modes[m], mode(k0 + m), "the plan keeps the gait's stance sequence");
    assert!(plan.transition_count() >= 2, "the plan steps like the gait: {} events", plan.transition_count());
}

/// `gait-start-s` pins the gait's knot 0 to robot time (issue 18, a planner swapped in while
/// walking): with `gait-start-s = 0`, a planner whose first estimate is at 2.0 s plans from the
/// gait's knot 200 — mid-trot, two feet in the air — not from knot 0, the stand before the walk
/// (where it starts when the setting is ignored), and a second planner started 0.5 s later agrees
/// with the first on the gait's knot from then on.
#[test]
fn gait_start_s_pins_the_gait_clock_to_robot_time() {
    let a1 = A1::a1().unwrap();
    let gait = trot();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let cfg: planner_process::config::PlannerConfig = toml::from_str("gait-start-s = 0.0").unwrap();
    assert_eq!(cfg.gait_start_s, Some(0.0));
    let mut settings = cfg.mpc_settings(planner_process::config::Clock::LockStep).unwrap();
    settings.problem.max_iterations = 1;
    let build = |start: Option<f64>| planner_process::worker::build_mpc(&a1, settings, Some(&gait), start, Arc::clone(&pool)).unwrap();
    let state = |k: usize| planner::gait::knot_state(&a1, &gait.knots[k]);
    let mode = |k: usize| StanceSet::from_mask(u32::from(gait.knots[k].mask));
    assert_eq!(gait.knots[0].mask, 0b1111, "the gait stands at its knot 0");
    assert_eq!(gait.knots[200].mask.count_ones(), 2, "and trots at 2.0 s");

    let mut a = build(cfg.gait_start_s);
    assert_eq!(a.problem.origin(), Some(0.0));
    a.solve(2.0, &state(200), mode(200)).unwrap();
    assert_eq!(a.problem.offset(), 200, "the first solve at 2.0 s compares with the gait's knot at 2.0 s");
    assert_eq!(a.problem.reference.mode(a.problem.offset()), mode(200));
    assert_eq!(a.problem.solver.trajectory().modes[0], mode(200), "the plan starts in the trot's mode");

    let mut b = build(cfg.gait_start_s);
    for (t, k) in [(2.5, 250), (2.73, 273)] {
        a.solve(t, &state(k), mode(k)).unwrap();
        b.solve(t, &state(k), mode(k)).unwrap();
        assert_eq!((a.problem.offset(), b.problem.offset()), (k, k), "planners started at 2.0 and 2.5 s agree at {t} s");
    }

    // Ignored (absent), the first solve at 2.0 s is the gait's knot 0: the stand.
    let mut c = build(None);
    c.solve(2.0, &state(200), mode(200)).unwrap();
    assert_eq!((c.problem.origin(), c.problem.offset()), (Some(2.0), 0));
}
