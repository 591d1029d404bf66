//! Hot loops allocate nothing: a simulator step (contacts, saturation, a fall onto the body), a
//! scenario tick (noise, delay line, events) and a sequential batch run, counted by a global
//! allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use sim::{BatchRollout, MotorCommand, PolicyInput, RolloutSpec, Scenario, ScenarioRunner, SimParams, Simulator};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
}

#[test]
fn steps_ticks_and_sequential_batches_allocate_nothing() {
    let mut sim = Simulator::a1(SimParams::default()).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.05).unwrap();
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    let mut saturating = MotorCommand::torques(&[50.0; 12]);
    saturating.motors[0].q = f64::NAN;
    let n = allocations_in(|| {
        for k in 0..400 {
            let cmd = if k % 50 == 0 { &saturating } else { &hold };
            sim.step(&mut s, cmd).unwrap();
        }
    });
    assert_eq!(n, 0, "Simulator::step allocated");

    // Limp from the stand: the robot collapses onto its knees and trunk (body contacts).
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let mut body_contact_steps = 0;
    let n = allocations_in(|| {
        for _ in 0..1000 {
            body_contact_steps += usize::from(sim.step(&mut s, &MotorCommand::ZERO).unwrap().body_contact_mask != 0);
        }
    });
    assert!(body_contact_steps > 100, "the collapse must reach the body: {body_contact_steps}");
    assert_eq!(n, 0, "Simulator::step allocated in body contact");

    let scenario = Scenario::from_toml(
        "duration-s = 0.3\ninput-delay-s = 0.01\n[randomize]\n[[push]]\ntime-s = 0.1\nspeed-mps = 0.5\n[[motor-block]]\ntime-s = 0.2\nduration-s = 0.05\n",
    )
    .unwrap();
    let mut runner = ScenarioRunner::new(&dynamics::Model::a1().unwrap(), &scenario).unwrap();
    let n = allocations_in(|| {
        while runner.ended().is_none() {
            runner.tick(&hold).unwrap();
        }
    });
    assert_eq!(n, 0, "ScenarioRunner::tick allocated");

    let model = Arc::new(dynamics::Model::a1().unwrap());
    let spec = RolloutSpec { knots: 10, knot_dt: 0.01, substeps: 10 };
    let mut batch = BatchRollout::new(model, &SimParams::default(), spec, 4, 16).unwrap();
    let policy = |i: &PolicyInput<'_>, c: &mut MotorCommand| {
        *c = hold;
        c.motors[1].tau = 0.1 * i.rollout as f64;
    };
    let start = sim.stand_state(&robot::STAND_POSE, 0.01).unwrap();
    batch.run_sequential(&start, 4, &policy).unwrap();
    let n = allocations_in(|| batch.run_sequential(&start, 4, &policy).unwrap());
    assert_eq!(n, 0, "BatchRollout::run_sequential allocated");
}
