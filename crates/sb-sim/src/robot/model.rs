//! The H1 model parsed and checked once from its URDF, then instantiated into any number of worlds.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rapier3d::prelude::*;
use rapier3d_urdf::{urdf_rs, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::h1::{JOINT_NAMES, NUM_JOINTS, ROOT_LINK};
use super::visual::{link_visuals, Visual};
use crate::error::{Result, SimError};

/// Limits of one actuated joint, from the URDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f32,
    pub upper: f32,
    pub effort: f32,
    pub velocity: f32,
}

/// A validated robot description. Cheap to share (`Arc`) between worlds.
#[derive(Clone, Debug)]
pub struct RobotModel {
    path: PathBuf,
    /// The URDF as the simulator sees it: without `<visual>` elements, which would otherwise keep
    /// massless frames (wrists, imu) as bodies of their own instead of merging them.
    urdf: urdf_rs::Robot,
    /// Every link's drawing geometry, taken out of the URDF at load time.
    visuals: Vec<(String, Vec<Visual>)>,
    /// Per actuated joint (spec order).
    pub limits: [JointLimits; NUM_JOINTS],
    /// Sum of all `<inertial>` masses, kg.
    pub total_mass: f32,
    /// Every URDF link name, including massless frames (wrists, imu).
    pub link_names: Vec<String>,
}

/// Where a URDF link lives in the simulation: a rigid body, plus a fixed offset for frames that the
/// loader merged into their parent (massless fixed links such as the wrists).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Index into [`RobotInstance::bodies`].
    pub body: usize,
    pub offset: Pose,
}

/// One actuated joint inside a world.
#[derive(Clone, Copy, Debug)]
pub struct JointHandle {
    /// Link index inside the multibody (its generalized-coordinate offset is read live, because
    /// pinning the root removes the six root DoFs).
    pub link_id: usize,
    pub child: RigidBodyHandle,
    pub parent: RigidBodyHandle,
    /// Joint axis in the child body frame.
    pub axis_local: Vector,
}

/// The robot as inserted into one `PhysicsWorld`.
#[derive(Clone, Debug)]
pub struct RobotInstance {
    pub multibody: MultibodyIndex,
    pub root: RigidBodyHandle,
    /// Rigid bodies of the kept links, with their URDF names.
    pub bodies: Vec<(String, RigidBodyHandle)>,
    pub joints: [JointHandle; NUM_JOINTS],
    pub frames: HashMap<String, Frame>,
    /// Collider → index into `bodies`.
    pub collider_body: HashMap<ColliderHandle, usize>,
}

impl RobotInstance {
    pub fn frame(&self, name: &str) -> Result<Frame> {
        self.frames.get(name).copied().ok_or_else(|| SimError::UnknownLink(name.to_string()))
    }
}

pub(super) fn to_pose(p: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        Vector::new(p.xyz[0] as f32, p.xyz[1] as f32, p.xyz[2] as f32),
        Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, p.rpy[2] as f32, p.rpy[1] as f32, p.rpy[0] as f32),
    )
}

impl RobotModel {
    /// Reads and validates a URDF file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|source| SimError::Io { path: path.clone(), source })?;
        Self::from_urdf_str(&text, &path)
    }

    /// Parses URDF text; `path` is only used in error messages.
    pub fn from_urdf_str(text: &str, path: &Path) -> Result<Self> {
        let path = path.to_path_buf();
        let urdf = urdf_rs::read_from_string(text)
            .map_err(|e| SimError::MalformedUrdf { path: path.clone(), message: e.to_string() })?;
        let invalid = |message: String| SimError::InvalidRobot { path: path.clone(), message };

        // The rapier loader indexes links by name without checking: validate the graph first.
        let link_names: Vec<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        let mut is_child: HashMap<&str, &str> = HashMap::new();
        for j in &urdf.joints {
            for end in [&j.parent.link, &j.child.link] {
                if !link_names.contains(end) {
                    return Err(invalid(format!("joint `{}` refers to missing link `{end}`", j.name)));
                }
            }
            if is_child.insert(&j.child.link, &j.name).is_some() {
                return Err(invalid(format!("link `{}` has two parent joints", j.child.link)));
            }
        }
        let roots: Vec<&String> = link_names.iter().filter(|n| !is_child.contains_key(n.as_str())).collect();
        if roots.len() != 1 || roots[0] != ROOT_LINK {
            return Err(invalid(format!("expected a single root link `{ROOT_LINK}`, found roots {roots:?}")));
        }
        // With one parent per link and a single root, a link that does not lead up to the root
        // lies on a joint cycle, which the loader accepts but the solver cannot handle.
        let parent_of: HashMap<&str, &str> =
            urdf.joints.iter().map(|j| (j.child.link.as_str(), j.parent.link.as_str())).collect();
        for name in &link_names {
            let mut current = name.as_str();
            for _ in 0..link_names.len() {
                match parent_of.get(current) {
                    Some(parent) => current = parent,
                    None => break,
                }
            }
            if current != ROOT_LINK {
                return Err(invalid(format!("link `{name}` is not connected to `{ROOT_LINK}` (joint cycle)")));
            }
        }
        for link in &urdf.links {
            for c in &link.collision {
                if let urdf_rs::Geometry::Mesh { filename, .. } = &c.geometry {
                    return Err(invalid(format!(
                        "link `{}` uses mesh `{filename}` for collision; only primitives are supported",
                        link.name
                    )));
                }
            }
        }

        let mut limits = [JointLimits { lower: 0.0, upper: 0.0, effort: 0.0, velocity: 0.0 }; NUM_JOINTS];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let j = urdf
                .joints
                .iter()
                .find(|j| j.name == *name)
                .ok_or_else(|| SimError::MissingJoint { path: path.clone(), joint: name.to_string() })?;
            if !matches!(j.joint_type, urdf_rs::JointType::Revolute) {
                return Err(SimError::NotRevolute {
                    path: path.clone(),
                    joint: name.to_string(),
                    kind: format!("{:?}", j.joint_type).to_lowercase(),
                });
            }
            let l = &j.limit;
            if !(l.lower < l.upper) || !(l.effort > 0.0) {
                return Err(invalid(format!(
                    "joint `{name}` needs lower < upper and effort > 0 (got {} {} {})",
                    l.lower, l.upper, l.effort
                )));
            }
            let child = urdf.links.iter().find(|k| k.name == j.child.link).unwrap();
            if !(child.inertial.mass.value > 0.0) {
                return Err(invalid(format!("link `{}` moved by `{name}` has no mass", child.name)));
            }
            limits[i] = JointLimits {
                lower: l.lower as f32,
                upper: l.upper as f32,
                effort: l.effort as f32,
                velocity: l.velocity as f32,
            };
        }
        let total_mass = urdf.links.iter().map(|l| l.inertial.mass.value as f32).sum();
        let visuals = link_visuals(&urdf, path.parent().unwrap_or(Path::new(".")));
        let mut urdf = urdf;
        for link in &mut urdf.links {
            link.visual.clear();
        }
        Ok(Self { path, urdf, visuals, limits, total_mass, link_names })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every link's drawing geometry (URDF link order), for loggers and renderers.
    pub fn visuals(&self) -> &[(String, Vec<Visual>)] {
        &self.visuals
    }

    /// Inserts the robot with its root at the origin and every joint at zero.
    /// `friction` applies to every robot collider; `self_collisions` keeps contacts between
    /// non-adjacent links (adjacent ones never collide).
    pub fn instantiate(
        &self,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibodies: &mut MultibodyJointSet,
        friction: f32,
        self_collisions: bool,
    ) -> RobotInstance {
        let options = UrdfLoaderOptions {
            // Visuals are drawing only (`RobotModel::visuals`; the URDF kept here has none left).
            create_colliders_from_visual_shapes: false,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(friction)
                .friction_combine_rule(CoefficientCombineRule::Multiply),
            ..Default::default()
        };
        let loaded = UrdfRobot::from_robot(&self.urdf, options, self.path.parent().unwrap_or(Path::new(".")));
        let link_index: Vec<usize> = loaded.links.iter().map(|l| l.urdf_link_index).collect();
        let joint_index: Vec<usize> = loaded.joints.iter().map(|j| j.urdf_joint_index).collect();
        let mb_options =
            if self_collisions { UrdfMultibodyOptions::empty() } else { UrdfMultibodyOptions::DISABLE_SELF_CONTACTS };
        let handles = loaded.insert_using_multibody_joints(bodies, colliders, multibodies, mb_options);

        let body_names: Vec<(String, RigidBodyHandle)> =
            handles.links.iter().zip(&link_index).map(|(h, &i)| (self.urdf.links[i].name.clone(), h.body)).collect();
        let body_of = |name: &str| body_names.iter().position(|(n, _)| n == name);
        let root = body_names[body_of(ROOT_LINK).expect("validated root")].1;
        let multibody = multibodies.rigid_body_link(root).expect("root is in a multibody").multibody;

        let mut collider_body = HashMap::new();
        for (bi, h) in handles.links.iter().enumerate() {
            for c in &h.colliders {
                collider_body.insert(c.handle, bi);
            }
        }

        let joints = std::array::from_fn(|k| {
            let urdf_j = self.urdf.joints.iter().position(|j| j.name == JOINT_NAMES[k]).unwrap();
            let slot = joint_index.iter().position(|&i| i == urdf_j).expect("revolute joints are kept");
            let jh = &handles.joints[slot];
            let (mb, link_id) = multibodies.get(jh.joint.expect("multibody joint")).unwrap();
            let link = mb.link(link_id).unwrap();
            JointHandle {
                link_id,
                child: jh.link2,
                parent: jh.link1,
                axis_local: link.joint.data.local_frame2.rotation * Vector::X,
            }
        });

        RobotInstance { multibody, root, frames: self.frames(&body_names), bodies: body_names, joints, collider_body }
    }

    /// Every URDF link name → (kept body, fixed offset). Merged links are found by walking fixed
    /// joints up to the first link that became a rigid body.
    fn frames(&self, bodies: &[(String, RigidBodyHandle)]) -> HashMap<String, Frame> {
        let mut frames = HashMap::new();
        for name in &self.link_names {
            let mut offset = Pose::IDENTITY;
            let mut current = name.as_str();
            loop {
                if let Some(body) = bodies.iter().position(|(n, _)| n == current) {
                    frames.insert(name.clone(), Frame { body, offset });
                    break;
                }
                let Some(j) = self.urdf.joints.iter().find(|j| j.child.link == current) else { break };
                offset = to_pose(&j.origin) * offset;
                current = &j.parent.link;
            }
        }
        frames
    }
}
