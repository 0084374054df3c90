//! Scene objects around the robot: static boxes (tables, walls), dynamic boxes and spheres, and
//! non-colliding target markers. Positions are env-local (each world has its own origin).

use rapier3d::math::{Pose, Vector};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Cuboid { half_extents: Vector },
    Sphere { radius: f32 },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectKind {
    /// Fixed in the world (tables, walls).
    Static,
    /// Moves under gravity and contact.
    Dynamic { mass: f32 },
    /// Drawn only: no body, no collider, never touches anything.
    Marker,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSpec {
    pub name: String,
    pub shape: Shape,
    pub kind: ObjectKind,
    pub pose: Pose,
    pub friction: f32,
    /// RGBA, for viewers.
    pub color: [f32; 4],
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneSpec {
    pub name: String,
    pub objects: Vec<ObjectSpec>,
}

impl SceneSpec {
    /// The robot on a flat floor.
    pub fn empty() -> Self {
        Self { name: "empty".into(), objects: vec![] }
    }
}
