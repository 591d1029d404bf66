//! Coulomb friction: every contact force stays inside the friction cone, and a foot whose
//! required friction exceeds the cone slides — at the rate Coulomb's law predicts. A robot pushed
//! sideways at v0 on ground of friction μ slides v0²/(2μg) before it stops (friction does all the
//! work); a solver that clips the cone wrongly (a box instead of a disc, a wrong scale) or lets
//! feet stick beyond it misses that distance.

use nalgebra::Vector3;
use sim::{MotorCommand, SimParams, SimState, Simulator};

fn standing(mu: f64) -> (Simulator, SimState, MotorCommand) {
    let mut p = SimParams::default();
    p.contact.friction = mu;
    let mut sim = Simulator::a1(p).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    for _ in 0..1000 {
        sim.step(&mut s, &hold).unwrap();
    }
    (sim, s, hold)
}

fn push_sideways(s: &mut SimState, speed: f64) {
    let body = s.base_rotation().inverse() * Vector3::new(0.0, speed, 0.0);
    for a in 0..3 {
        s.v[a] += body[a];
    }
}

#[test]
fn contact_forces_stay_in_the_friction_cone_through_a_drop_and_a_push() {
    let mu = 0.8;
    let mut p = SimParams::default();
    p.contact.friction = mu;
    let mut sim = Simulator::a1(p).unwrap();
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.2).unwrap();
    let hold = MotorCommand::pd_hold(&robot::STAND_POSE, robot::STANCE_KP, robot::STANCE_KD);
    let mut on_cone = 0;
    for k in 0..2500 {
        if k == 1200 {
            push_sideways(&mut s, 1.0);
        }
        let r = sim.step(&mut s, &hold).unwrap();
        for (i, f) in r.contact_force.iter().enumerate() {
            let t = f.xy().norm();
            assert!(f.z >= 0.0, "step {k} foot {i}: pulling normal force {f:?}");
            assert!(t <= mu * f.z * (1.0 + 1e-9) + 1e-9, "step {k} foot {i}: outside the cone {f:?}");
            if f.z > 1.0 && t > 0.999 * mu * f.z {
                on_cone += 1;
            }
        }
    }
    assert!(on_cone > 20, "the push must load the cone's boundary ({on_cone} foot-steps)");
}

#[test]
fn a_foot_slides_when_the_cone_is_exceeded_as_far_as_coulomb_predicts() {
    let (mu, v0) = (0.1, 1.0);
    let (mut sim, mut s, hold) = standing(mu);
    let feet0 = sim.foot_positions(&s).unwrap();
    push_sideways(&mut s, v0);
    let mut sliding_steps = 0;
    for _ in 0..1500 {
        let r = sim.step(&mut s, &hold).unwrap();
        for f in r.contact_force.iter().filter(|f| f.z > 1.0) {
            let t = f.xy().norm();
            if (t - mu * f.z).abs() < 1e-6 * f.z {
                sliding_steps += 1;
            }
        }
    }
    let feet = sim.foot_positions(&s).unwrap();
    let predicted = v0 * v0 / (2.0 * mu * 9.81);
    for i in 0..4 {
        let slide = (feet[i] - feet0[i]).y;
        assert!((slide - predicted).abs() < 0.05 * predicted, "foot {i} slid {slide} m, Coulomb predicts {predicted} m");
    }
    assert!(sliding_steps > 3000, "forces on the cone while sliding ({sliding_steps} foot-steps)");
    assert!(s.base_velocity_world().norm() < 0.01, "stopped: {}", s.base_velocity_world());
}
