//! The per-iteration path allocates nothing once the solver is built, rayon path included:
//! linearisation (parallel over knots on the pool), the backward pass, a parallel batch of 14
//! simulator rollouts (12 step sizes, α = 0, the reference) and their scoring. A counting
//! global allocator (this test binary only, every thread) records allocations while `ON` is set.

use dynamics::StanceSet;
use hilqr::rollout::{BatchRollout, Candidate, PolicyBatch, PolicyScratch, RolloutShape, RolloutSlot, RolloutSpec};
use hilqr::solver::forward::trajectory_cost;
use hilqr::HybridSystem;
use planner::{ProblemSettings, TrackingProblem, A1};
use robot::NQ;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

struct Counting;
static ON: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn one_iteration_allocates_nothing() {
    let a1 = A1::a1().unwrap();
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
    let settings = ProblemSettings { max_iterations: 2, ..ProblemSettings::default() };
    let mut p = TrackingProblem::stand(&a1, &settings, Some(Arc::clone(&pool))).unwrap();
    let mut x0 = p.stand.x;
    x0[NQ + 1] = 1.0; // an iterate with contact events
    p.solve(&x0, StanceSet::ALL4).unwrap();
    assert!(p.solver.trajectory().transition_count() > 0, "the iterate should have events");
    let traj = p.solver.trajectory().clone();
    let rc = p.solver.reference_candidate_mut().clone();
    let st = p.solver.settings;
    let n = traj.horizon();
    let candidates: Vec<Candidate> = (0..12).map(|i| Candidate::Step(0.5f64.powi(i))).chain([Candidate::Step(0.0), Candidate::Reference]).collect();
    let engine = p.solver.rollout_engine();
    let shape = RolloutShape { knots: n, substeps: st.substeps, max_events_per_step: st.integrator.max_events_per_step, forces_per_knot: engine.forces_per_knot() };
    let mut slots: Vec<_> = candidates.iter().map(|_| RolloutSlot::new(&shape, PolicyScratch::new(a1.create_data(), st.max_segments, n), engine.create_workspace(&shape), StanceSet::ALL4)).collect();
    let gains = p.solver.gains().clone();
    let spec = RolloutSpec { t0: 0.0, dt: traj.dt, substeps: st.substeps, x0, mode0: StanceSet::ALL4 };
    let run = |tag: u64, slots: &mut [_]| {
        let batch = PolicyBatch { system: &a1, integrator: &st.integrator, rule: st.extension, iterate: (&traj, &gains, tag), reference: Some((&rc.traj, &rc.gains, tag + 1)), candidates: &candidates, budget: None };
        engine.rollout_batch(Some(&pool), &spec, &batch, slots);
    };
    run(100, &mut slots); // warm-up: first touches of every buffer
    ON.store(true, Ordering::SeqCst);
    run(102, &mut slots);
    for s in slots.iter_mut() {
        trajectory_cost(&p.solver.cost, &mut s.buffer.traj);
    }
    ON.store(false, Ordering::SeqCst);
    let rollout_allocs = COUNT.swap(0, Ordering::SeqCst);
    assert!(slots.iter().all(|s| s.status.is_ok()), "{:?}", slots.iter().map(|s| &s.status).collect::<Vec<_>>());
    p.solver.compute_gains().unwrap(); // warm-up
    ON.store(true, Ordering::SeqCst);
    p.solver.compute_gains().unwrap();
    ON.store(false, Ordering::SeqCst);
    let gain_allocs = COUNT.swap(0, Ordering::SeqCst);
    assert_eq!(rollout_allocs, 0, "rollouts and scoring allocated");
    assert_eq!(gain_allocs, 0, "linearisation and backward pass allocated");
}
