//! The robot: H1 facts (joint order, gains) and the URDF model loaded into rapier multibodies.

pub mod h1;
mod model;
pub mod visual;

pub use model::{Frame, JointHandle, JointLimits, RobotInstance, RobotModel};
pub use visual::{Visual, VisualShape};
