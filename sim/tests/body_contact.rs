//! A fall is a fall: the trunk, hips, thighs and knees collide with the ground like the feet
//! (same speculative velocity-level contact), so a robot that lands on them stops on the floor
//! instead of sinking through it, the contact is reported, and the impact does not create energy.
//!
//! Each landing test also runs its scenario with the body points switched off
//! ([`Simulator::set_body_collision`]) and checks that the robot then does sink: the scenario
//! really lands on the shapes it is about, so the bounds above it are not met by accident.

use std::f64::consts::PI;

use dynamics::{kinetic_energy, potential_energy, Data};
use nalgebra::{UnitQuaternion, Vector3};
use sim::contact::body::{index, mask_of, NUM_BODY_POINTS};
use sim::{BatchRollout, MotorCommand, PolicyInput, RolloutSpec, SimParams, SimState, Simulator};

/// How far below the ground a body point may be found, m: the simulator's promised penetration
/// tolerance (at rest) plus 1 mm for the impact step (the speculative contact stops a point at
/// the surface; what is left is the linearisation of one step's rotation).
fn allowed_depth(params: &SimParams) -> f64 {
    params.contact.penetration_tolerance + 1e-3
}

/// The stand pose turned upside down (rolled π about the base's x axis) with the trunk's top
/// face `clearance` m above the ground: it lands on the trunk, legs in the air.
fn upside_down(sim: &mut Simulator, clearance: f64) -> SimState {
    let mut s = sim.stand_state(&robot::STAND_POSE, 0.0).unwrap();
    let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
    s.q[3] = r.i;
    s.q[4] = r.j;
    s.q[5] = r.k;
    s.q[6] = r.w;
    s.q[2] = robot::fall::TRUNK_BOX[2] / 2.0 + clearance;
    s.contact_mask = 0;
    s
}

/// Kneeling: thighs vertical, calves folded up (feet 17 cm above the knees), base at `height`.
const KNEEL: [f64; 12] = [0.0, 0.0, -2.6, 0.0, 0.0, -2.6, 0.0, 0.0, -2.6, 0.0, 0.0, -2.6];

fn kneeling(sim: &mut Simulator, clearance: f64) -> SimState {
    let mut s = sim.stand_state(&KNEEL, 0.0).unwrap();
    s.q[2] = 0.0;
    let gaps = sim.body_gaps(&s).unwrap();
    let knee = gaps[index::KNEES].iter().cloned().fold(f64::INFINITY, f64::min);
    s.q[2] = clearance - knee;
    s.contact_mask = sim.touching_mask(&s).unwrap();
    assert_eq!(s.contact_mask, 0, "the feet are up");
    s
}

/// Lowest gap of the points in `range` over a run, and the last step's body contact mask.
struct Landing {
    lowest: f64,
    last_mask: u32,
    final_state: SimState,
}

fn run(sim: &mut Simulator, mut s: SimState, command: &MotorCommand, steps: usize, range: std::ops::Range<usize>) -> Landing {
    let mut lowest = f64::INFINITY;
    for _ in 0..steps {
        let r = sim.step(&mut s, command).unwrap();
        assert!(r.fault.is_none(), "{:?}", r.fault);
        lowest = r.body_gap[range.clone()].iter().cloned().fold(lowest, f64::min);
    }
    let gaps = sim.body_gaps(&s).unwrap();
    lowest = gaps[range].iter().cloned().fold(lowest, f64::min);
    Landing { lowest, last_mask: sim.last_report().body_contact_mask, final_state: s }
}

#[test]
fn a_robot_dropped_upside_down_lands_on_its_trunk_and_rests_on_the_floor() {
    let params = SimParams::default();
    let mut sim = Simulator::a1(params).unwrap();
    let start = upside_down(&mut sim, 0.1);
    // Limp motors: nothing holds the legs, the trunk takes the landing.
    let landing = run(&mut sim, start.clone(), &MotorCommand::ZERO, 2000, index::TRUNK_CORNERS);
    let depth = allowed_depth(&params);
    assert!(landing.lowest >= -depth, "a trunk corner went {:.4} m below the ground (allowed {depth})", -landing.lowest);
    let trunk = landing.last_mask & mask_of(index::TRUNK_CORNERS);
    assert!(trunk.count_ones() >= 3, "resting on the trunk's top face: corner mask {trunk:#010b}");
    let s = &landing.final_state;
    let top_down = s.base_rotation() * Vector3::z();
    assert!(top_down.z < -0.9, "still upside down: {top_down:?}");
    assert!((s.q[2] - robot::fall::TRUNK_BOX[2] / 2.0).abs() < 0.01, "base at {} m", s.q[2]);
    let report = sim.last_report();
    let weight = 12.777 * 9.81;
    let carried: f64 = report.body_contact_force.iter().chain(report.contact_force.iter()).map(|f| f.z).sum();
    assert!((carried - weight).abs() < 0.05 * weight, "the ground carries the robot: {carried} N of {weight} N");

    // Control: feet-only contact lets the trunk through the floor.
    sim.set_body_collision(false);
    let through = run(&mut sim, start, &MotorCommand::ZERO, 2000, index::TRUNK_CORNERS);
    assert!(through.lowest < -0.1 && through.last_mask == 0, "without body shapes the trunk must sink: {}", through.lowest);
}

#[test]
fn a_kneeling_robot_rests_on_its_knees() {
    let params = SimParams::default();
    let mut sim = Simulator::a1(params).unwrap();
    let start = kneeling(&mut sim, 0.01);
    let hold = MotorCommand::pd_hold(&KNEEL, robot::STANCE_KP, robot::STANCE_KD);
    let landing = run(&mut sim, start.clone(), &hold, 1500, index::KNEES);
    let depth = allowed_depth(&params);
    assert!(landing.lowest >= -depth, "a knee went {:.4} m below the ground (allowed {depth})", -landing.lowest);
    assert_eq!(landing.last_mask, mask_of(index::KNEES), "on all four knees and nothing else: {:#022b}", landing.last_mask);
    assert_eq!(landing.final_state.contact_mask, 0, "feet in the air");
    assert!(landing.final_state.v.amax() < 1e-3, "at rest: |v|max = {}", landing.final_state.v.amax());

    sim.set_body_collision(false);
    let through = run(&mut sim, start, &hold, 1500, index::KNEES);
    assert!(through.lowest < -0.1, "without body shapes the knees must sink: {}", through.lowest);
}

/// Total mechanical energy T + V (the motors are limp and undamped, so nothing else stores or
/// supplies any).
fn energy(model: &dynamics::Model, data: &mut Data, s: &SimState) -> f64 {
    kinetic_energy(model, data, &s.q, &s.v).unwrap() + potential_energy(model, data, &s.q).unwrap()
}

/// A velocity-level contact may only take energy out: the speculative constraint stops a point
/// at the surface (inelastic), friction dissipates, and Baumgarte only acts on a penetration the
/// speculative rule leaves. A wrong Delassus block (too small: impulses too large) throws the
/// body back up; a point that joins too late penetrates and is pushed out. Both add energy.
#[test]
fn a_body_impact_does_not_create_energy() {
    let params = SimParams::default();
    let mut sim = Simulator::a1(params).unwrap();
    let model = sim.model().clone();
    let mut data = Data::new(&model);
    // Upside down 0.1 m above the floor, tumbling a little so corners land one after the other.
    let mut s = upside_down(&mut sim, 0.1);
    s.v[3] = 1.5;
    s.v[4] = -1.0;
    let e0 = energy(&model, &mut data, &s);
    let mut e = e0;
    let mut worst_gain: f64 = 0.0;
    let mut body_steps = 0;
    for _ in 0..1500 {
        sim.step(&mut s, &MotorCommand::ZERO).unwrap();
        let e1 = energy(&model, &mut data, &s);
        if sim.last_report().body_contact_mask != 0 {
            body_steps += 1;
            worst_gain = worst_gain.max(e1 - e);
        }
        e = e1;
    }
    eprintln!("energy {e0:.4} J → {e:.4} J; largest gain in a body-contact step {worst_gain:.2e} J over {body_steps} steps");
    assert!(body_steps > 100, "the body must land: {body_steps} steps with body contact");
    // Semi-implicit Euler loses ½ m g² dt² ≈ 6e-4 J per step in free fall; a gain above a
    // thousandth of that per contact step is energy the contact made.
    assert!(worst_gain < 1e-6, "a body-contact step gained {worst_gain:.3e} J");
    assert!(e < e0, "the landing dissipates: {e0} → {e}");
}

/// The planner's rollouts (`sim::batch`) step the same `Simulator`: a rollout that falls onto
/// the trunk stops on the floor there too, bit for bit as the stepped simulator.
#[test]
fn batch_rollouts_collide_with_the_body_shapes_too() {
    let params = SimParams::default();
    let model = std::sync::Arc::new(dynamics::Model::a1().unwrap());
    let mut sim = Simulator::new(model.clone(), params).unwrap();
    let start = upside_down(&mut sim, 0.05);
    let spec = RolloutSpec { knots: 60, knot_dt: 0.01, substeps: 10 };
    let mut batch = BatchRollout::new(model, &params, spec, 1, 1).unwrap();
    let limp = |_: &PolicyInput<'_>, c: &mut MotorCommand| *c = MotorCommand::ZERO;
    batch.run_sequential(&start, 1, &limp).unwrap();
    let by_hand = run(&mut sim, start, &MotorCommand::ZERO, 600, index::TRUNK_CORNERS).final_state;
    let rollout = batch.rollout(0);
    let last = &rollout.q[spec.knots];
    assert!(last.iter().zip(by_hand.q.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "rollout ≠ stepping");
    assert!((last[2] - robot::fall::TRUNK_BOX[2] / 2.0).abs() < 0.01, "the rollout's trunk rests on the floor: z = {}", last[2]);
}

/// Two falls from one state are bit-identical (body contacts, warm starts and all), and every
/// body point's force is in the friction cone.
#[test]
fn falls_are_deterministic_and_body_forces_stay_in_the_cone() {
    let params = SimParams::default();
    let mu = params.contact.friction;
    let fall = || {
        let mut sim = Simulator::a1(params).unwrap();
        let mut s = upside_down(&mut sim, 0.05);
        s.v[1] = 0.5; // sliding sideways as it lands
        s.v[3] = 2.0;
        let (mut log, mut touched) = (Vec::new(), 0u32);
        for _ in 0..800 {
            let r = sim.step(&mut s, &MotorCommand::ZERO).unwrap();
            for f in &r.body_contact_force {
                let t = (f.x * f.x + f.y * f.y).sqrt();
                assert!(f.z >= 0.0 && t <= mu * f.z * (1.0 + 1e-9) + 1e-9, "outside the cone: {f:?}");
            }
            touched |= r.body_contact_mask;
            log.extend(s.q.iter().chain(s.v.iter()).map(|x| x.to_bits()));
            log.push(u64::from(r.body_contact_mask));
        }
        (log, touched)
    };
    let ((a, touched), (b, _)) = (fall(), fall());
    assert!(a == b, "two falls differ");
    assert!(touched & mask_of(index::TRUNK_CORNERS) != 0, "the fall must land on the trunk: {touched:#b}");
    assert_eq!(NUM_BODY_POINTS, 20);
}
