//! The Convex MPC baseline as a planner process (see `baselines::process`).

fn main() {
    baselines::process::main(centroidal::PlannerKind::ConvexMpc);
}
