//! Motor order and names.
//!
//! The one motor order used on every topic of the stack is the Unitree SDK's (a1.md A.3):
//! legs FR, FL, RR, RL, each with hip (abduction, axis x), thigh (hip pitch, axis y) and calf
//! (knee, axis y); motor index = 3·leg + joint. Any other order (e.g. Pinocchio's alphabetical
//! FL, FR, RL, RR) lives only inside `dynamics`, behind one permutation table.

/// Number of legs.
pub const NUM_LEGS: usize = 4;
/// Number of actuated joints (motors 0..12 of the SDK's 20 slots).
pub const NUM_MOTORS: usize = 12;
/// Motor slots in the SDK's packets; only the first [`NUM_MOTORS`] are used.
pub const NUM_MOTOR_SLOTS: usize = 20;
/// Configuration dimension of the floating-base model: position (3), quaternion (4), joints (12).
pub const NQ: usize = 7 + NUM_MOTORS;
/// Velocity (tangent) dimension: base linear (3), base angular (3), joints (12).
pub const NV: usize = 6 + NUM_MOTORS;
/// Tangent dimension of the full state (q, v): 2 · [`NV`].
pub const NDX: usize = 2 * NV;
/// Dimension of the full state vector (q, v) in coordinates: [`NQ`] + [`NV`].
pub const NX: usize = NQ + NV;

/// A leg, in SDK order (its discriminant is the SDK leg index).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Leg {
    /// Front right, SDK index 0.
    FrontRight = 0,
    /// Front left, SDK index 1.
    FrontLeft = 1,
    /// Rear right, SDK index 2.
    RearRight = 2,
    /// Rear left, SDK index 3.
    RearLeft = 3,
}

impl Leg {
    /// All legs in SDK order.
    pub const ALL: [Leg; NUM_LEGS] = [Leg::FrontRight, Leg::FrontLeft, Leg::RearRight, Leg::RearLeft];

    /// SDK leg index (0..4).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The leg with SDK index `i`, if `i < 4`.
    pub const fn from_index(i: usize) -> Option<Leg> {
        match i {
            0 => Some(Leg::FrontRight),
            1 => Some(Leg::FrontLeft),
            2 => Some(Leg::RearRight),
            3 => Some(Leg::RearLeft),
            _ => None,
        }
    }

    /// Two-letter prefix used in URDF names ("FR", "FL", "RR", "RL").
    pub const fn prefix(self) -> &'static str {
        match self {
            Leg::FrontRight => "FR",
            Leg::FrontLeft => "FL",
            Leg::RearRight => "RR",
            Leg::RearLeft => "RL",
        }
    }

    /// +1 for front legs, −1 for rear legs (the URDF's `front_hind`).
    pub const fn front_hind(self) -> f64 {
        match self {
            Leg::FrontRight | Leg::FrontLeft => 1.0,
            Leg::RearRight | Leg::RearLeft => -1.0,
        }
    }

    /// +1 for left legs, −1 for right legs (the URDF's `mirror`).
    pub const fn mirror(self) -> f64 {
        match self {
            Leg::FrontLeft | Leg::RearLeft => 1.0,
            Leg::FrontRight | Leg::RearRight => -1.0,
        }
    }

    /// Bit of this leg in a 4-bit contact mask (bit i = SDK leg i).
    pub const fn mask_bit(self) -> u8 {
        1 << (self as u8)
    }
}

/// A joint within a leg; its discriminant is the joint's index within the leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum JointKind {
    /// Abduction/adduction, axis x.
    Hip = 0,
    /// Hip pitch, axis y.
    Thigh = 1,
    /// Knee, axis y.
    Calf = 2,
}

impl JointKind {
    /// All joints of a leg, proximal to distal.
    pub const ALL: [JointKind; 3] = [JointKind::Hip, JointKind::Thigh, JointKind::Calf];

    /// URDF suffix ("hip", "thigh", "calf").
    pub const fn name(self) -> &'static str {
        match self {
            JointKind::Hip => "hip",
            JointKind::Thigh => "thigh",
            JointKind::Calf => "calf",
        }
    }
}

/// SDK motor index of `joint` on `leg` (3·leg + joint).
pub const fn motor_index(leg: Leg, joint: JointKind) -> usize {
    3 * (leg as usize) + joint as usize
}

/// Leg and joint of SDK motor `i` (`i < 12`).
pub const fn motor_leg_joint(i: usize) -> (Leg, JointKind) {
    let leg = match Leg::from_index(i / 3) {
        Some(l) => l,
        None => panic!("motor index out of range"),
    };
    let joint = match i % 3 {
        0 => JointKind::Hip,
        1 => JointKind::Thigh,
        _ => JointKind::Calf,
    };
    (leg, joint)
}

/// URDF joint names in SDK motor order.
pub const MOTOR_NAMES: [&str; NUM_MOTORS] = [
    "FR_hip_joint",
    "FR_thigh_joint",
    "FR_calf_joint",
    "FL_hip_joint",
    "FL_thigh_joint",
    "FL_calf_joint",
    "RR_hip_joint",
    "RR_thigh_joint",
    "RR_calf_joint",
    "RL_hip_joint",
    "RL_thigh_joint",
    "RL_calf_joint",
];

/// URDF foot link names in SDK leg order.
pub const FOOT_NAMES: [&str; NUM_LEGS] = ["FR_foot", "FL_foot", "RR_foot", "RL_foot"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motor_names_follow_sdk_order_leg_then_joint() {
        for i in 0..NUM_MOTORS {
            let (leg, joint) = motor_leg_joint(i);
            assert_eq!(motor_index(leg, joint), i);
            assert_eq!(MOTOR_NAMES[i], format!("{}_{}_joint", leg.prefix(), joint.name()));
        }
        assert_eq!(motor_index(Leg::FrontLeft, JointKind::Hip), 3);
        assert_eq!(motor_index(Leg::RearRight, JointKind::Thigh), 7);
    }

    #[test]
    fn foot_names_and_mask_bits_follow_leg_index() {
        for leg in Leg::ALL {
            assert_eq!(Leg::from_index(leg.index()), Some(leg));
            assert_eq!(FOOT_NAMES[leg.index()], format!("{}_foot", leg.prefix()));
            assert_eq!(leg.mask_bit(), 1 << leg.index());
        }
        assert_eq!(Leg::from_index(4), None);
    }

    #[test]
    fn dimensions_are_the_floating_base_ones() {
        assert_eq!((NQ, NV, NX, NDX), (19, 18, 37, 36));
    }
}
