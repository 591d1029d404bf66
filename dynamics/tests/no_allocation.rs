//! No algorithm allocates once `Data` is built: a counting global allocator (this test binary
//! only) records every allocation made by the current thread while `counting` is on, and every
//! hot-path call is run under it. Any `clone`, `Vec` growth or dynamic temporary in an algorithm
//! makes the count non-zero.

mod common;

use dynamics::spatial::Force;
use dynamics::*;
use nalgebra::DVector;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ON.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ON.with(|c| c.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    COUNT.with(|c| c.set(0));
    ON.with(|c| c.set(true));
    f();
    ON.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

#[test]
fn hot_path_calls_allocate_nothing_after_data_is_built() {
    let (model, mut data) = common::a1();
    let mut rng = common::rng(41);
    let q = common::random_q(&model, &mut rng);
    let v = common::random_v(&model, &mut rng, 1.0);
    let a = common::random_v(&model, &mut rng, 1.0);
    let tau = common::random_tau(&model, &mut rng);
    let mut fext = vec![Force::zero(); model.nbodies()];
    let forces = DVector::from_element(12, 1.0);
    let mut q_out = DVector::zeros(model.nq);
    let mut v_out = DVector::zeros(model.nv);
    let mut heights = [0.0; 4];
    // The allocator must see allocations at all (guards against a dead counter).
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 10]))) > 0);
    let n = allocations(|| {
        forward_kinematics(&model, &mut data, &q).unwrap();
        foot_kinematics(&model, &mut data, &q, &v).unwrap();
        foot_positions(&model, &mut data, &q).unwrap();
        foot_heights(&model, &mut data, &q, &mut heights).unwrap();
        foot_jacobians(&model, &mut data, &q).unwrap();
        foot_velocities(&model, &mut data, &q, &v).unwrap();
        foot_kinematics_in_base(&model, &mut data, &q, &v).unwrap();
        delassus(&model, &mut data, &q, StanceSet::ALL4).unwrap();
        rnea(&model, &mut data, &q, &v, &a).unwrap();
        rnea_with_forces(&model, &mut data, &q, &v, &a, &fext).unwrap();
        foot_forces_to_wrenches(&model, &data, &forces, &mut fext).unwrap();
        nonlinear_effects(&model, &mut data, &q, &v).unwrap();
        gravity_torques(&model, &mut data, &q).unwrap();
        crba(&model, &mut data, &q).unwrap();
        all_terms(&model, &mut data, &q, &v).unwrap();
        cholesky(&model, &mut data).unwrap();
        v_out.copy_from(&tau);
        mass_solve_in_place(&model, &data, &mut v_out).unwrap();
        aba(&model, &mut data, &q, &v, &tau).unwrap();
        aba_with_forces(&model, &mut data, &q, &v, &tau, &fext).unwrap();
        for mask in 0..16 {
            stance_dynamics(&model, &mut data, &q, &v, &tau, StanceSet::from_mask(mask)).unwrap();
            impact_map(&model, &mut data, &q, &v, StanceSet::from_mask(mask)).unwrap();
        }
        stand_torques(&model, &mut data, &q, StanceSet::ALL4).unwrap();
        centroidal(&model, &mut data, &q, &v).unwrap();
        kinetic_energy(&model, &mut data, &q, &v).unwrap();
        potential_energy(&model, &mut data, &q).unwrap();
        integrate(&model, &q, &v, &mut q_out).unwrap();
        difference(&model, &q, &q_out, &mut v_out).unwrap();
    });
    assert_eq!(n, 0, "{n} allocations in the hot path");
    // The derivative half (issue 6).
    let (mut jq, mut jw) = (nalgebra::DMatrix::zeros(18, 18), nalgebra::DMatrix::zeros(18, 18));
    let map = MotorMap::new(&model).unwrap();
    let qs = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE).unwrap();
    // Event states where the events really are transversal, so that the calls below run to the
    // end (an early error exit would hide allocations further in). Touchdown: standing pose,
    // the whole robot falling at 0.5 m/s, feet 0 and 1 in stance.
    let s = StanceSet::from_mask(0b0011);
    let mut v_td = DVector::zeros(model.nv);
    v_td[2] = -0.5;
    let tau_td = stand_torques(&model, &mut data, &qs, StanceSet::ALL4).unwrap().clone();
    // Liftoff of foot 1: the first random state at which its normal force decreases.
    let (q_lo, v_lo) = (0..200)
        .map(|_| (qs.clone(), common::random_v(&model, &mut rng, 1.0)))
        .find(|(q, v)| hybrid::liftoff_saltation(&model, &mut data, q, v, &tau_td, s, 1).is_ok())
        .expect("a transversal liftoff state");
    let v_up = -&v_td;
    let td = hybrid::Event::Touchdown(2);
    let places = [hybrid::EventPlacement::AtEnd, hybrid::EventPlacement::Exact];
    for place in places {
        hybrid::event_step_derivatives(&model, &mut data, &qs, &v_td, &tau_td, s, 0.01, td, 0.5, place)
            .expect("transversal touchdown inside the step");
    }
    let n = allocations(|| {
        rnea_derivatives(&model, &mut data, &q, &v, &a).unwrap();
        aba_derivatives(&model, &mut data, &q, &v, &tau).unwrap();
        for mask in 0..16 {
            let s = StanceSet::from_mask(mask);
            stance_dynamics_derivatives(&model, &mut data, &q, &v, &tau, s).unwrap();
            if mask > 0 {
                impact_map_derivatives(&model, &mut data, &q, &v, s).unwrap();
            }
            hybrid::flow_jacobians(&model, &mut data, &q, &v, &tau, s).unwrap();
            hybrid::step(&model, &mut data, &q, &v, &tau, s, 0.01).unwrap();
            hybrid::step_derivatives(&model, &mut data, &q, &v, &tau, s, 0.01).unwrap();
        }
        hybrid::integrate_jacobians(&model, &q, &v, &mut jq, &mut jw).unwrap();
        // Events at states where they are transversal: every call must succeed.
        hybrid::touchdown_saltation(&model, &mut data, &qs, &v_td, &tau_td, s, 2).unwrap();
        hybrid::liftoff_saltation(&model, &mut data, &q_lo, &v_lo, &tau_td, s, 1).unwrap();
        let later = StanceSet::from_mask(0b1100);
        hybrid::simultaneous_touchdown_saltation(&model, &mut data, &qs, &v_td, &tau_td, s, later).unwrap();
        for place in places {
            hybrid::event_step_derivatives(&model, &mut data, &qs, &v_td, &tau_td, s, 0.01, td, 0.5, place).unwrap();
            let lo = hybrid::Event::Liftoff(1);
            hybrid::event_step_derivatives(&model, &mut data, &q_lo, &v_lo, &tau_td, s, 0.01, lo, 0.0, place).unwrap();
        }
        // Error exits allocate nothing either: touchdown of a foot moving up.
        assert!(hybrid::touchdown_saltation(&model, &mut data, &qs, &v_up, &tau_td, s, 2).is_err());
    });
    assert_eq!(n, 0, "{n} allocations in the derivative calls");
}
