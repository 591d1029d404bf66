//! The layout contract of topic payloads, checked by the compiler.
//!
//! Shared-memory slots are zeroed and then borrowed as `&mut T` ([`crate::TopicPublisher::publish_with`]),
//! and recordings turn samples into bytes and bytes back into samples (`record`). Both are sound
//! only for *plain* types: [`Plain`] is the `unsafe` marker of that contract, and [`plain!`] is the
//! only way this crate implements it — it lists every field of a struct and asserts at compile time
//! that
//!
//! - every field is itself [`Plain`] (integers, floats, arrays of them, other checked structs —
//!   never `bool`, `char`, enums, references or pointers, which have invalid bit patterns),
//! - the fields sit in declaration order, each right after the previous one (no padding before any
//!   field, which with declaration order is exactly the `#[repr(C)]` layout), and
//! - the sizes of the listed fields add up to `size_of::<T>()` (no trailing padding, and no field
//!   left out of the list: adding a field to a topic without listing it here fails to compile).
//!
//! So every byte of a plain value is a field byte (initialised, no padding), every bit pattern is a
//! valid value, and all zeros is a valid value.
//!
//! ```
//! #[derive(Clone, Copy)]
//! #[repr(C)]
//! struct Ok { a: u64, b: [u8; 4], c: u32 }
//! msgs::plain!(Ok { a, b, c });
//! ```
//!
//! Padding after `a` does not compile:
//!
//! ```compile_fail,E0080
//! #[derive(Clone, Copy)]
//! #[repr(C)]
//! struct Padded { a: u8, b: u64 }
//! msgs::plain!(Padded { a, b });
//! ```
//!
//! Nor does a field left out of the list, or a field type with invalid bit patterns:
//!
//! ```compile_fail,E0080
//! #[derive(Clone, Copy)]
//! #[repr(C)]
//! struct Missing { a: u64, b: u64 }
//! msgs::plain!(Missing { a });
//! ```
//!
//! ```compile_fail,E0277
//! #[derive(Clone, Copy)]
//! #[repr(C)]
//! struct Flag { a: u64, b: bool, _pad: [u8; 7] }
//! msgs::plain!(Flag { a, b, _pad });
//! ```

/// A type whose values are plain bytes: `#[repr(C)]`-equivalent layout with no padding, every bit
/// pattern a valid value (so in particular all zeros), no pointers, no `Drop`.
///
/// # Safety
///
/// Implementors guarantee all of the above. Inside `msgs` every struct implementation comes from
/// [`plain!`], which checks the layout at compile time; the primitive and array implementations
/// below are the base cases.
pub unsafe trait Plain: Copy + 'static {}

// SAFETY: integers and floats have no padding and accept every bit pattern.
unsafe impl Plain for u8 {}
// SAFETY: as above.
unsafe impl Plain for u16 {}
// SAFETY: as above.
unsafe impl Plain for u32 {}
// SAFETY: as above.
unsafe impl Plain for u64 {}
// SAFETY: as above.
unsafe impl Plain for i8 {}
// SAFETY: as above.
unsafe impl Plain for i16 {}
// SAFETY: as above.
unsafe impl Plain for i32 {}
// SAFETY: as above.
unsafe impl Plain for i64 {}
// SAFETY: as above (every bit pattern is some float, NaNs included; `validate()` rejects those).
unsafe impl Plain for f32 {}
// SAFETY: as above.
unsafe impl Plain for f64 {}
// SAFETY: an array is its elements back to back (size is a multiple of alignment, so there is no
// padding between them); plain elements make a plain array.
unsafe impl<T: Plain, const N: usize> Plain for [T; N] {}

/// Size of a field, given an accessor; requires the field's type to be [`Plain`].
#[doc(hidden)]
pub const fn plain_field_size<T, F: Plain>(_field: fn(&T) -> &F) -> usize {
    core::mem::size_of::<F>()
}

/// Implement [`Plain`] for a struct after checking its layout at compile time (see the module
/// docs). Every field must be listed, in declaration order.
#[macro_export]
#[doc(hidden)]
macro_rules! plain {
    ($ty:ty { $($field:ident),+ $(,)? }) => {
        const _: () = {
            let mut offset = 0usize;
            $(
                assert!(
                    core::mem::offset_of!($ty, $field) == offset,
                    concat!("layout of ", stringify!($ty), ": padding before `", stringify!($field), "`, or fields listed out of declaration order")
                );
                offset += $crate::topics::layout::plain_field_size(|s: &$ty| &s.$field);
            )+
            assert!(
                offset == core::mem::size_of::<$ty>(),
                concat!("layout of ", stringify!($ty), ": trailing padding, or a field missing from its plain! list")
            );
        };
        // SAFETY: the const block above proves, at compile time, that the listed fields are all
        // `Plain`, tile the struct without gaps in declaration order and cover all of it.
        unsafe impl $crate::topics::layout::Plain for $ty {}
    };
}

use super::*;
use crate::header::Header;

plain!(Header { schema_version, _reserved, seq, stamp_ns, publisher_id });

plain!(MotorState { q, dq, ddq, tau_est, temperature, motor_mode, _pad });
plain!(Imu { quaternion_xyzw, gyroscope, accelerometer });
plain!(LowState { header, robot_time_ns, motors, imu, foot_force, source, _pad });

plain!(MotorCmd { q, dq, tau, kp, kd, motor_mode, _pad });
plain!(LowCmd { header, motors, estimated_state_seq, robot_time_ns, trajectory_id, plan_t0_robot_ns, plan_final, _pad });

plain!(EstimatedState {
    header,
    low_state_seq,
    robot_time_ns,
    base_position,
    base_orientation_xyzw,
    base_linear_velocity_world,
    base_angular_velocity_body,
    joint_q,
    joint_dq,
    foot_position_world,
    contact_probability,
    covariance_diagonal,
    contact_mask,
    _pad,
    health_flags,
});
plain!(GroundTruth { state });

plain!(Knot { q, v, u, k, grf, contact_mask, _pad });
plain!(TransitionRecord { knot_index, mask_before, mask_after, _pad, time_s, x_minus, x_plus, forward_extension, backward_extension });
plain!(Trajectory {
    header,
    trajectory_id,
    t0_robot_ns,
    knot_dt,
    knot_count,
    transition_count,
    planner_iteration,
    converged,
    final_plan,
    _pad,
    solve_start_ns,
    solve_duration_ns,
    estimated_state_seq,
    cost,
    knots,
    transitions,
});

plain!(LoopStats {
    header,
    process_name,
    iterations,
    period_us,
    jitter_p50_us,
    jitter_p99_us,
    jitter_max_us,
    deadline_misses,
    dropped_inputs,
    invalid_inputs,
    state_code,
    _pad,
});
plain!(ScenarioEvent { header, robot_time_ns, vector, duration_s, value, kind, _pad });
plain!(OperatorCommand { header, mode, _pad });
