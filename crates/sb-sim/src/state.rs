//! Plain-data snapshots of one world, for observations, rewards, metrics and logs.

use rapier3d::math::{Pose, Rotation, Vector};

use crate::robot::h1::NUM_JOINTS;

/// Everything needed to put the robot into a given configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct InitState {
    pub base_position: Vector,
    pub base_rotation: Rotation,
    /// World frame, of the pelvis centre of mass.
    pub base_linvel: Vector,
    /// World frame.
    pub base_angvel: Vector,
    pub q: [f32; NUM_JOINTS],
    pub qd: [f32; NUM_JOINTS],
}

/// Base (pelvis) state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseState {
    /// Pelvis frame origin, world.
    pub position: Vector,
    pub rotation: Rotation,
    /// Pelvis centre-of-mass velocity, world frame.
    pub linvel_world: Vector,
    pub angvel_world: Vector,
    pub linvel_body: Vector,
    pub angvel_body: Vector,
    /// Gravity direction in the body frame.
    pub projected_gravity: Vector,
    /// Roll, pitch, yaw, each in (−π, π].
    pub rpy: [f32; 3],
}

/// Joint state in spec order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    pub q: [f32; NUM_JOINTS],
    pub qd: [f32; NUM_JOINTS],
    /// Applied PD torque (clipped), N·m.
    pub tau: [f32; NUM_JOINTS],
}

/// Contact on one robot body or scene object during the last physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Contact {
    /// Net *normal* contact force acting on the body, world frame, N (rapier reports normal
    /// impulses only; friction is not included).
    pub force: Vector,
}

impl Contact {
    pub fn magnitude(&self) -> f32 {
        self.force.length()
    }
}

/// A named pose, world frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkPose {
    pub name: String,
    pub pose: Pose,
}
