//! Conservation laws of the free-floating robot (no gravity, no contact, no torque): linear and
//! angular momentum about the centre of mass stay constant and kinetic energy does not grow,
//! while the joints swing through each other's motion. A wrong bias term, a wrong velocity
//! update (e.g. applying M⁻¹ in the wrong frame) or a stray motor torque breaks them.
//! The step is first order (semi-implicit Euler), so momentum is kept to O(dt²) per step, not
//! exactly: the bounds below (0.1 %, 0.2 %) are what a correct scheme meets at dt = 1 ms over
//! 1 s; a missing Coriolis term or a frame error gives errors of order one.

use std::sync::Arc;

use dynamics::{centroidal, kinetic_energy, Data, Model};
use nalgebra::Vector3;
use sim::{MotorCommand, SimParams, Simulator};

#[test]
fn a_free_floating_robot_keeps_its_momentum_and_does_not_gain_energy() {
    let mut model = Model::a1().unwrap();
    model.gravity = Vector3::zeros();
    let model = Arc::new(model);
    let mut sim = Simulator::new(model.clone(), SimParams::default()).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 10.0).unwrap();
    for (i, x) in s.v.iter_mut().enumerate() {
        *x = 0.3 * ((i as f64) * 1.7).sin(); // tumbling base, swinging legs
    }
    let mut data = Data::new(&model);
    let momentum = |data: &mut Data, s: &sim::SimState| {
        let h = centroidal(&model, data, &s.q, &s.v).unwrap();
        (h.linear_momentum, h.angular_momentum)
    };
    let (p0, l0) = momentum(&mut data, &s);
    let e0 = kinetic_energy(&model, &mut data, &s.q, &s.v).unwrap();
    let mut e_max: f64 = e0;
    for _ in 0..1000 {
        let r = sim.step(&mut s, &MotorCommand::ZERO).unwrap();
        assert_eq!(r.contact_mask, 0);
        e_max = e_max.max(kinetic_energy(&model, &mut data, &s.q, &s.v).unwrap());
    }
    let (p1, l1) = momentum(&mut data, &s);
    eprintln!("relative drift over 1 s: linear {:.2e}, angular {:.2e}, energy {:.2e}", (p1 - p0).norm() / p0.norm(), (l1 - l0).norm() / l0.norm(), e_max / e0 - 1.0);
    assert!((p1 - p0).norm() < 1e-3 * p0.norm(), "linear momentum {p0} → {p1}");
    assert!((l1 - l0).norm() < 2e-3 * l0.norm(), "angular momentum {l0} → {l1}");
    assert!(e_max <= e0 * (1.0 + 1e-3), "kinetic energy grew: {e0} → max {e_max}");
    assert!(l0.norm() > 0.01 && p0.norm() > 0.1, "the test must move");
}
