//! The Unitree A1 as a rigid-body model: the one implementation of its kinematics and dynamics
//! for the whole stack (simulator, estimator, tracker, planner).
//!
//! Modelled on Pinocchio: an immutable [`Model`] built once from a URDF, a scratch [`Data`]
//! (one per thread) that every algorithm writes into, and algorithms as free functions
//! `f(&model, &mut data, inputs…) -> Result<&output_in_data, DynamicsError>`. Nothing allocates
//! after `Data::new` (checked by `tests/no_allocation.rs` with a counting global allocator).
//!
//! # The A1 model
//! [`Model::a1`] parses the shipped `urdf/a1.urdf`, written from Unitree's newest parameter set
//! (unitree_ros `a1_description/xacro/const.xacro`, commit 49e936b, 2022-02-11: trunk 6.0 kg,
//! hip 0.595, thigh 0.888, calf 0.151, foot 0.06 → 12.776 kg, plus the 0.001 kg IMU link;
//! geometry 0.1805/0.047/0.0838/0.2/0.2 m). Limits, armature (0.01 kg·m², a modelling choice
//! shared with MuJoCo Menagerie) and the foot radius (0.02 m) come from the `robot` crate, and a
//! test checks that the URDF agrees with it. Any URDF with a floating base and fixed, revolute
//! or continuous joints loads with [`Model::from_urdf_str`] (continuous joints take one angle in
//! q, unlike Pinocchio's (cos, sin)).
//!
//! # Conventions (Pinocchio's, so values compare directly)
//! - q = [base position (world), base quaternion (x, y, z, w), 12 joint angles] (nq = 19);
//!   v = [base linear velocity, base angular velocity (both in the base frame), 12 joint rates]
//!   (nv = 18). τ and q̈ have nv entries; τ's base rows are a base wrench (zero on a robot).
//! - Joints are in Pinocchio's model order (FL, FR, RL, RR); [`MotorMap`] is the one permutation
//!   to the SDK motor order (FR, FL, RR, RL × hip, thigh, calf).
//! - Feet are spheres: foot `i` is SDK leg `i`; positions, velocities and Jacobians are of the
//!   sphere centre in world axes ("LOCAL_WORLD_ALIGNED"); foot height = centre z − radius.
//!   A [`StanceSet`] is a bitmask over feet (bit i = SDK leg i = `robot::Leg::mask_bit`).
//! - Besides the feet, [`Model::a1_collision_points`] gives the spheres a falling A1 lands on
//!   (trunk box corners, hips, thigh shoulders, knees; [`CollisionPoint`]), for a simulator.
//! - Spatial vectors are ordered (linear, angular); [`spatial::Motion`], [`spatial::Force`] and
//!   [`spatial::Inertia`] are distinct types.
//! - Every algorithm is generic over [`Scalar`] (`f64`, or num-dual's `Dual64` for exact
//!   derivative checks via [`Model::cast`]).
//!
//! # Algorithms
//! | call | result in `data` |
//! |---|---|
//! | [`forward_kinematics`], [`forward_kinematics_acceleration`] | `kinematics.{local, world, velocity, acceleration}` |
//! | [`foot_positions`], [`foot_jacobians`], [`foot_velocities`], [`foot_kinematics`], [`foot_heights`] | `feet.{position, velocity, jacobian, drift}` |
//! | [`point_jacobian`], [`point_jacobian_columns`] (any point fixed to a body, e.g. a [`CollisionPoint`]) | caller's matrix / callback |
//! | [`foot_kinematics_in_base`] (estimator leg FK) | `feet.{position_in_base, velocity_in_base, jacobian_in_base}` |
//! | [`rnea`], [`rnea_with_forces`], [`nonlinear_effects`], [`gravity_torques`] | `rnea.{tau, nle, gravity}` |
//! | [`foot_forces_to_wrenches`] (world foot forces → `fext`) | caller's slice |
//! | [`crba`], [`cholesky`], [`mass_solve_in_place`] | `crba.{mass_matrix, ltdl}` |
//! | [`all_terms`] (simulator: M, factor, b, foot kinematics in one call) | `crba`, `rnea.nle`, `feet` |
//! | [`aba`], [`aba_with_forces`] | `aba.ddq` |
//! | [`stance_dynamics`] (eq. 40-41), [`impact_map`], [`delassus`] | `contact.{ddq, force, v_plus, impulse, delassus}` |
//! | [`stand_torques`], [`stand_configuration`], [`centroidal`], [`kinetic_energy`], [`potential_energy`] | `helpers.*` |
//! | [`integrate`], [`difference`], [`lie`] (SE(3)/SO(3) exp/log, right Jacobians) | caller's buffers |
//! | [`rnea_derivatives`] (∂τ/∂q in the tangent space, ∂τ/∂v, ∂τ/∂a = M) | `derivatives.{tau, dtau_dq, dtau_dv, dtau_da}` |
//! | [`aba_derivatives`] (∂q̈/∂q, ∂q̈/∂v, M⁻¹; Pinocchio's `computeABADerivatives`) | `derivatives.{ddq, ddq_dq, ddq_dv, minv}` |
//! | [`stance_dynamics_derivatives`] (q̈ and λ w.r.t. q, v, τ, any stance set) | `contact_derivatives.{ddq_dq, ddq_dv, ddq_dtau, force_dq, force_dv, force_dtau}` |
//! | [`impact_map_derivatives`] (∂v⁺/∂q analytical, ∂v⁺/∂v⁻, ∂Λ) | `contact_derivatives.{v_plus_dq, v_plus_dv, impulse_dq, impulse_dv}` |
//! | [`hybrid::flow_jacobians`], [`hybrid::integrate_jacobians`] (D_x F, D_τ F; dIntegrate) | `hybrid.{flow_dx, flow_dtau}`, caller's buffers |
//! | [`hybrid::touchdown_saltation`], [`hybrid::liftoff_saltation`], [`hybrid::simultaneous_touchdown_saltation`] (eq. 1) | `hybrid.{saltation, saltation_dtau, reset_dx, guard_dx, guard_dtau, f_minus, f_plus, v_plus}` |
//! | [`hybrid::step`], [`hybrid::step_derivatives`], [`hybrid::event_step_derivatives`] (eq. 27-28 or exact) | `hybrid.{q_next, v_next, step_a, step_b}` |
//!
//! # Example
//! ```
//! use dynamics::{aba, crba, stance_dynamics, stand_configuration, stand_torques, Data, Model, MotorMap, StanceSet};
//! use nalgebra::DVector;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let model = Model::a1()?;
//! let mut data = Data::new(&model);
//! let map = MotorMap::new(&model)?;
//! // Stand pose with the feet on the ground and the torques that hold it on four feet.
//! let q = stand_configuration(&model, &mut data, &map, &robot::STAND_POSE)?;
//! let tau = stand_torques(&model, &mut data, &q, StanceSet::ALL4)?.clone();
//! assert!(tau.rows(0, 6).amax() < 1e-6); // four feet balance the base
//! let v = DVector::zeros(model.nv);
//! let mut joint_tau = tau.clone();
//! joint_tau.rows_mut(0, 6).fill(0.0);
//! let ddq = stance_dynamics(&model, &mut data, &q, &v, &joint_tau, StanceSet::ALL4)?.ddq;
//! assert!(ddq.amax() < 1e-6); // and the robot stays still
//! // Without ground contact and without torque, the robot at rest falls at g as one rigid body.
//! let ddq = aba(&model, &mut data, &q, &v, &DVector::zeros(model.nv))?;
//! assert!((ddq[2] + 9.81).abs() < 1e-9 && ddq.rows(6, 12).amax() < 1e-9);
//! let m = crba(&model, &mut data, &q)?;
//! assert!((m[(0, 0)] - 12.777).abs() < 1e-9);
//! # Ok(())
//! # }
//! ```
//!
//! # Development
//! - `python3 dynamics/scripts/gen_urdf.py > dynamics/urdf/a1.urdf` regenerates the URDF.
//! - `pip install pin==4.1.0 && python3 dynamics/scripts/golden.py` rewrites
//!   `tests/data/golden.json` (Pinocchio values at 20 seeded states plus a non-A1 tree); CI only
//!   reads the file.
//! - `cargo bench -p dynamics` (criterion) and
//!   `cargo run --release -p dynamics --example bench -- --json [--pinocchio]` time the hot path;
//!   `--pinocchio` interleaves `scripts/pin_bench.py` runs and prints the ratios.
//! - The derivative half (issue 6) keeps its workspaces in [`derivative_data`]; its tests use
//!   [`Model::cast`] to dual numbers as the oracle (`tests/derivatives.rs`,
//!   `tests/contact_derivatives.rs`) and an event-driven flow for the saltation matrices
//!   (`tests/saltation.rs`).
#![warn(missing_docs)]

pub mod algorithm;
pub mod chart;
pub mod configuration;
pub mod data;
pub mod derivative_data;
pub mod hybrid;
pub mod error;
pub mod lie;
pub mod model;
pub mod scalar;
pub mod spatial;

pub use algorithm::aba::{aba, aba_with_forces};
pub use algorithm::aba_derivatives::{aba_derivatives, AbaDerivatives};
pub use algorithm::contact_derivatives::{
    impact_map_derivatives, stance_dynamics_derivatives, ImpactDerivatives, StanceDerivatives,
};
pub use algorithm::rnea_derivatives::{rnea_derivatives, RneaDerivatives};
pub use algorithm::centroidal::{centroidal, kinetic_energy, potential_energy};
pub use algorithm::cholesky::{cholesky, mass_solve_in_place};
pub use algorithm::contact::{delassus, stance_dynamics, StanceSet, StanceSolution};
pub use algorithm::coulomb_impact::{
    coulomb_impact_map, coulomb_impact_map_derivatives, impact_map_with_slip, CoulombImpactDerivatives,
    CoulombImpactSolution, SlideRows, Slip,
};
pub use algorithm::crba::crba;
pub use algorithm::feet::{
    foot_forces_to_wrenches, foot_heights, foot_jacobians, foot_jacobians_at_placements, foot_kinematics,
    foot_kinematics_in_base, foot_positions, foot_velocities,
};
pub use algorithm::impact::{impact_map, ImpactSolution};
pub use algorithm::kinematics::{forward_kinematics, forward_kinematics_acceleration};
pub use algorithm::points::{point_jacobian, point_jacobian_columns};
pub use algorithm::rnea::{gravity_torques, nonlinear_effects, nonlinear_effects_at_placements, rnea, rnea_with_forces};
pub use algorithm::stand::{stand_configuration, stand_torques};
pub use algorithm::terms::all_terms;
pub use chart::{difference_state, integrate_state, integrate_state_jacobians, SdkChart};
pub use configuration::{difference, integrate, neutral};
pub use data::Data;
pub use error::{DynamicsError, ModelError};
pub use model::{CollisionKind, CollisionPoint, Foot, Model, ModelOptions, MotorMap};
pub use scalar::Scalar;
