//! The four example systems of the paper's Sec. V, as library modules.

pub mod bouncing_ball;

pub use bouncing_ball::{BallMode, BouncingBall};
pub mod spring_ball;
pub use spring_ball::{SpringBall, SpringMode};
pub mod curved_surface;
pub use curved_surface::{CurvedSurface, SurfaceMode};
pub mod quadcopter;
pub use quadcopter::{QuadMode, Quadcopter};
pub mod ball_mpc;
