//! What a link looks like: the URDF's `<visual>` elements with their resolved colours. Only
//! drawing reads this (Foxglove logs, renderers); the simulation reads collision shapes alone, and
//! the rapier loader is told to make no colliders from visuals.

use std::path::PathBuf;

use rapier3d::prelude::Pose;
use rapier3d_urdf::urdf_rs;

use super::model::to_pose;

/// Colour of a visual whose material names no colour (and of collision stand-ins).
pub const DEFAULT_RGBA: [f32; 4] = [0.7, 0.7, 0.72, 1.0];

/// A drawable shape in its link's frame. Cylinders and capsules lie along their local z axis (URDF).
#[derive(Clone, Debug, PartialEq)]
pub enum VisualShape {
    Box {
        size: [f32; 3],
    },
    Cylinder {
        radius: f32,
        length: f32,
    },
    Capsule {
        radius: f32,
        length: f32,
    },
    Sphere {
        radius: f32,
    },
    /// A mesh file, resolved against the URDF's directory.
    Mesh {
        path: PathBuf,
        scale: [f32; 3],
    },
}

/// One visual element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct Visual {
    /// Pose of the shape in its link's frame.
    pub origin: Pose,
    pub shape: VisualShape,
    pub rgba: [f32; 4],
}

/// The visuals of every link, in URDF link order. A link with no `<visual>` is drawn from its
/// collision shapes (in [`DEFAULT_RGBA`]), so that everything the simulator collides with is seen;
/// a link with neither (a bare frame) has an empty list.
pub fn link_visuals(urdf: &urdf_rs::Robot, urdf_dir: &std::path::Path) -> Vec<(String, Vec<Visual>)> {
    let colour = |m: &Option<urdf_rs::Material>| -> [f32; 4] {
        let Some(m) = m else { return DEFAULT_RGBA };
        let named = || urdf.materials.iter().find(|g| g.name == m.name).and_then(|g| g.color.as_ref());
        m.color.as_ref().or_else(named).map_or(DEFAULT_RGBA, |c| c.rgba.map(|v| v as f32))
    };
    let shape = |g: &urdf_rs::Geometry| -> VisualShape {
        match g {
            urdf_rs::Geometry::Box { size } => VisualShape::Box { size: size.map(|v| v as f32) },
            urdf_rs::Geometry::Cylinder { radius, length } => {
                VisualShape::Cylinder { radius: *radius as f32, length: *length as f32 }
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                VisualShape::Capsule { radius: *radius as f32, length: *length as f32 }
            }
            urdf_rs::Geometry::Sphere { radius } => VisualShape::Sphere { radius: *radius as f32 },
            urdf_rs::Geometry::Mesh { filename, scale } => VisualShape::Mesh {
                path: urdf_dir.join(filename.trim_start_matches("file://")),
                scale: scale.as_ref().map_or([1.0; 3], |s| s.map(|v| v as f32)),
            },
        }
    };
    urdf.links
        .iter()
        .map(|link| {
            let visuals: Vec<Visual> = if link.visual.is_empty() {
                link.collision
                    .iter()
                    .map(|c| Visual { origin: to_pose(&c.origin), shape: shape(&c.geometry), rgba: DEFAULT_RGBA })
                    .collect()
            } else {
                link.visual
                    .iter()
                    .map(|v| Visual {
                        origin: to_pose(&v.origin),
                        shape: shape(&v.geometry),
                        rgba: colour(&v.material),
                    })
                    .collect()
            };
            (link.name.clone(), visuals)
        })
        .collect()
}
