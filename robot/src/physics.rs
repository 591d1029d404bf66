//! Physical constants of the robot's world, defined once (`msgs` conventions, `dynamics` model,
//! `estimator` filter and `sim` all read them from here).

/// Standard gravity, m/s² (the magnitude; world z is up, so gravity is (0, 0, −`GRAVITY`)).
pub const GRAVITY: f64 = 9.81;

/// Gravity acceleration in the world frame (z up), m/s².
pub const GRAVITY_WORLD: [f64; 3] = [0.0, 0.0, -GRAVITY];
