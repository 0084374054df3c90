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

    /// BoxPush (spec §3.2): a 0.9 × 1.5 × 0.05 m table with its top at z = 1.0 m, a 1 kg 0.1 m cube
    /// at its near edge, and the goal marker. The task env randomises box and goal per episode.
    pub fn box_push() -> Self {
        let cube_half = Vector::splat(0.05);
        Self {
            name: "box_push".into(),
            objects: vec![
                ObjectSpec {
                    name: "table".into(),
                    shape: Shape::Cuboid { half_extents: Vector::new(0.45, 0.75, 0.025) },
                    kind: ObjectKind::Static,
                    pose: Pose::from_translation(Vector::new(1.0, 0.0, 0.975)),
                    friction: 1.0,
                    color: [0.55, 0.4, 0.3, 1.0],
                },
                ObjectSpec {
                    name: "box".into(),
                    shape: Shape::Cuboid { half_extents: cube_half },
                    kind: ObjectKind::Dynamic { mass: 1.0 },
                    pose: Pose::from_translation(Vector::new(0.6, 0.0, 1.05)),
                    friction: 1.0,
                    color: [0.9, 0.6, 0.1, 1.0],
                },
                ObjectSpec {
                    name: "goal".into(),
                    shape: Shape::Cuboid { half_extents: cube_half },
                    kind: ObjectKind::Marker,
                    pose: Pose::from_translation(Vector::new(0.65, 0.0, 1.05)),
                    friction: 0.0,
                    color: [0.1, 0.8, 0.2, 0.4],
                },
            ],
        }
    }

    /// FarReach (spec §3.1): open floor and a marker for each wrist target (drawn only).
    pub fn far_reach() -> Self {
        let marker = |name: &str, color: [f32; 4]| ObjectSpec {
            name: name.into(),
            shape: Shape::Sphere { radius: 0.04 },
            kind: ObjectKind::Marker,
            pose: Pose::from_translation(Vector::new(0.3, 0.0, 1.0)),
            friction: 0.0,
            color,
        };
        Self {
            name: "far_reach".into(),
            objects: vec![marker("left_target", [0.9, 0.2, 0.2, 0.8]), marker("right_target", [0.2, 0.3, 0.9, 0.8])],
        }
    }

    /// Scenes by name, for command lines and bindings.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "empty" => Some(Self::empty()),
            "box_push" => Some(Self::box_push()),
            "far_reach" => Some(Self::far_reach()),
            _ => None,
        }
    }

    pub const NAMES: [&'static str; 3] = ["empty", "box_push", "far_reach"];
}
