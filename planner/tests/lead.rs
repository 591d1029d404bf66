//! Planning from a predicted state (`MpcSettings::lead_knots`, the planner's
//! `real-time-lead-ms`): a warm-started solve at t rolls the previous plan out from the state for
//! the lead and plans from there, with knot 0 at t + lead. A robot that followed the previous
//! plan is predicted near that plan's own state at t + lead.

use dynamics::StanceSet;
use planner::{Mpc, MpcSettings, ProblemSettings, A1};
use std::sync::Arc;

fn mpc(a1: &A1, lead_knots: usize) -> Mpc {
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let problem = ProblemSettings { horizon: 20, max_iterations: 2, ..ProblemSettings::default() };
    Mpc::new(a1, MpcSettings { problem, budget: None, settle_start: false, lead_knots }, Some(pool)).unwrap()
}

#[test]
fn a_leading_solve_starts_at_the_predicted_state_the_lead_ahead() {
    let a1 = A1::a1().unwrap();
    let mut x = planner::Stand::new(&a1, &robot::STAND_POSE).unwrap().x;
    x[robot::NQ + 1] = 0.3; // lateral base velocity: the plan moves
    for lead in [0usize, 3] {
        let mut m = mpc(&a1, lead);
        m.solve(1.0, &x, StanceSet::ALL4).unwrap();
        assert_eq!(m.last_start(), 1.0, "a cold start never leads");
        let first = m.problem.solver.trajectory().clone();
        // Two knots later the robot is where the plan said.
        assert!(m.leads_at(1.02) == (lead > 0));
        m.solve(1.02, &first.xs[2], first.modes[2]).unwrap();
        let second = m.problem.solver.trajectory();
        let start = 1.02 + lead as f64 * 0.01;
        assert!((m.last_start() - start).abs() < 1e-12 && (second.t0 - start).abs() < 1e-12, "lead {lead}: starts at {} / {}", m.last_start(), second.t0);
        // Predicted along the first plan: the shifted plan followed from its own state, through
        // its knot data (the trace of the solver's substeps is not shifted, hilqr Trajectory::shift),
        // so near that plan's state at t + lead, not on it.
        let err = (second.xs[0] - first.xs[2 + lead]).norm();
        assert_eq!(second.modes[0], first.modes[2 + lead]);
        if lead == 0 {
            assert_eq!(err, 0.0, "no lead: the state itself");
        } else {
            let unpredicted = (first.xs[2] - first.xs[2 + lead]).norm();
            // Measured: 0.32 against 1.76 (0.18 of it).
            assert!(err < 0.3 * unpredicted, "lead {lead}: knot 0 is {err} from the first plan's state at {start} s, the estimate {unpredicted}");
        }
    }
}
