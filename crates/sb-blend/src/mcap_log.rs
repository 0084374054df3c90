//! MCAP logs that Foxglove opens as a 3D robot with plots (docs/foxglove.md).
//!
//! The scene and the frames are Foxglove's own protobuf schemas (`foxglove::schemas`, the SDK's
//! generated types and descriptors); our own scalars are JSON with a JSON schema.
//!
//! - `/tf` (`foxglove.FrameTransforms`), every control step: `world` → every URDF link (wrists and
//!   imu included) and every scene object;
//! - `/scene` (`foxglove.SceneUpdate`), at t = 0 and whenever a goal marker moves: each link's
//!   `<visual>` primitives in their URDF colours (collision shapes for a link without visuals),
//!   locked to the link's frame; the scene objects; the floor;
//! - `/metrics` (`sb.Metrics`), every control step: reward terms, task error, torque, power, base
//!   height;
//! - `/blend/weights` and `/blend/subgoals` (`sb.BlendWeights`, `sb.BlendSubgoals`), every control
//!   step of a blended policy: each skill's per-joint weight, and its clamped subgoal.
//!
//! A log of one rollout uses those names as they are. A log of several rollouts
//! ([`Layout::Grid`]) puts rollout k under `/rollout_k/…` topics and `rollout_k/…` frames, each on
//! its own floor tile of a grid (`world` → `rollout_k/world`), so that the 3D panel shows them side
//! by side and a plot can compare them.
//!
//! The log is written to `<path>.part` and renamed to `<path>` by [`McapLog::finish`]: a file at
//! `<path>` is always complete (footer and summary), whatever stopped the writer.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::eval::BlendView;
use foxglove::schemas::{
    Color, CubePrimitive, CylinderPrimitive, Duration, FrameTransform, FrameTransforms, ModelPrimitive, Pose as FgPose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use foxglove::Encode;
use mcap::records::MessageHeader;
use sb_sim::robot::{Visual, VisualShape};
use sb_sim::scene::{ObjectKind, ObjectSpec, Shape};
use sb_sim::{Pose, RobotModel, Vector, World};
use serde_json::{json, Value};

const METRICS: &str = r#"{"title":"sb.Metrics","type":"object","additionalProperties":{"type":"number"}}"#;
const BLEND_WEIGHTS: &str = r#"{"title":"sb.BlendWeights","type":"object","additionalProperties":{"type":"object","additionalProperties":{"type":"number"}}}"#;
const BLEND_SUBGOALS: &str =
    r#"{"title":"sb.BlendSubgoals","type":"object","additionalProperties":{"type":"array","items":{"type":"number"}}}"#;

/// Distance between neighbouring rollouts' floor tiles in a [`Layout::Grid`] log, m.
pub const GRID_SPACING: f32 = 4.0;
const FLOOR_RGBA: [f32; 4] = [0.35, 0.38, 0.4, 1.0];

/// Which rollouts a log holds and where they are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Rollout 0 only, under the plain topic and frame names.
    Single,
    /// Rollouts `0..n`, each under its own prefix, on a square grid of floor tiles.
    Grid(usize),
}

/// Topics, frame prefix and placement of one rollout in the log.
struct Rollout {
    topic: String,
    frame: String,
    /// Where its `world` lies in the log's `world` (grid layout only).
    origin: Option<[f32; 3]>,
    tf: u16,
    scene: u16,
    metrics: u16,
    blend: Option<(u16, u16)>,
    /// Marker poses of the last scene written (a change rewrites the scene).
    markers: Vec<[f32; 3]>,
}

/// Schema ids, registered once per file.
struct Schemas {
    tf: u16,
    scene: u16,
    metrics: u16,
    blend: Option<(u16, u16)>,
}

pub struct McapLog {
    /// Taken by `finish`.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// Where the finished log goes, and the `.part` file written until then.
    path: PathBuf,
    part: PathBuf,
    layout: Layout,
    /// Every URDF link with what to draw of it.
    visuals: Vec<(String, Vec<Visual>)>,
    schemas: Schemas,
    rollouts: HashMap<usize, Rollout>,
    sequence: u32,
}

fn mcap_err(e: mcap::McapError) -> String {
    format!("mcap: {e}")
}

fn time(t: f64) -> Timestamp {
    let ns = (t * 1e9).round() as u64;
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn vec3(v: Vector) -> Vector3 {
    Vector3 { x: v.x as f64, y: v.y as f64, z: v.z as f64 }
}

fn size3(s: [f32; 3]) -> Vector3 {
    Vector3 { x: s[0] as f64, y: s[1] as f64, z: s[2] as f64 }
}

fn pose(p: &Pose) -> FgPose {
    let r = p.rotation;
    FgPose {
        position: Some(vec3(p.translation)),
        orientation: Some(Quaternion { x: r.x as f64, y: r.y as f64, z: r.z as f64, w: r.w as f64 }),
    }
}

fn color(c: [f32; 4]) -> Color {
    Color { r: c[0] as f64, g: c[1] as f64, b: c[2] as f64, a: c[3] as f64 }
}

fn entity(frame: &str, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(time(0.0)),
        frame_id: frame.to_string(),
        id: id.to_string(),
        lifetime: Some(Duration::new(0, 0)), // forever
        frame_locked: true,
        ..Default::default()
    }
}

fn cube(e: &mut SceneEntity, p: &Pose, size: [f32; 3], rgba: [f32; 4]) {
    e.cubes.push(CubePrimitive { pose: Some(pose(p)), size: Some(size3(size)), color: Some(color(rgba)) });
}

fn sphere(e: &mut SceneEntity, p: &Pose, radius: f32, rgba: [f32; 4]) {
    let d = 2.0 * radius;
    e.spheres.push(SpherePrimitive { pose: Some(pose(p)), size: Some(size3([d; 3])), color: Some(color(rgba)) });
}

/// One visual element as Foxglove primitives (URDF cylinders and Foxglove's both lie along z).
fn add_visual(e: &mut SceneEntity, v: &Visual) {
    match &v.shape {
        VisualShape::Box { size } => cube(e, &v.origin, *size, v.rgba),
        VisualShape::Sphere { radius } => sphere(e, &v.origin, *radius, v.rgba),
        VisualShape::Cylinder { radius, length } | VisualShape::Capsule { radius, length } => {
            let d = 2.0 * radius;
            e.cylinders.push(CylinderPrimitive {
                pose: Some(pose(&v.origin)),
                size: Some(size3([d, d, *length])),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(color(v.rgba)),
            });
            if matches!(v.shape, VisualShape::Capsule { .. }) {
                for end in [-0.5, 0.5] {
                    let cap = v.origin * Pose::from_translation(Vector::new(0.0, 0.0, end * length));
                    sphere(e, &cap, *radius, v.rgba);
                }
            }
        }
        VisualShape::Mesh { path, scale } => e.models.push(ModelPrimitive {
            pose: Some(pose(&v.origin)),
            scale: Some(size3(*scale)),
            color: Some(color(v.rgba)),
            override_color: false,
            url: format!("file://{}", path.display()),
            ..Default::default()
        }),
    }
}

/// A scene object's shape, locked to its own frame `<prefix>object/<name>`.
fn object_entity(prefix: &str, spec: &ObjectSpec) -> SceneEntity {
    let frame = format!("{prefix}object/{}", spec.name);
    let mut e = entity(&frame, &frame);
    match spec.shape {
        Shape::Cuboid { half_extents: h } => cube(&mut e, &Pose::IDENTITY, (2.0 * h).to_array(), spec.color),
        Shape::Sphere { radius } => sphere(&mut e, &Pose::IDENTITY, radius, spec.color),
    }
    e
}

fn marker_positions(world: &World) -> Vec<[f32; 3]> {
    (0..world.objects().len())
        .filter(|&i| world.objects()[i].spec.kind == ObjectKind::Marker)
        .map(|i| world.object_pose(i).translation.to_array())
        .collect()
}

fn encode<M: Encode>(msg: &M) -> Result<Vec<u8>, String> {
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(1024));
    msg.encode(&mut buf).map_err(|e| format!("protobuf: {e}"))?;
    Ok(buf)
}

fn add_schema<M: Encode>(writer: &mut mcap::Writer<BufWriter<File>>) -> Result<u16, String> {
    let s = M::get_schema().expect("Foxglove's schemas come with their descriptors");
    writer.add_schema(&s.name, &s.encoding, &s.data).map_err(mcap_err)
}

impl McapLog {
    /// A log of `model` in `layout`, written to `path` once finished.
    pub fn create(path: &Path, model: &RobotModel, layout: Layout) -> Result<Self, String> {
        let part = part_path(path);
        let file = File::create(&part).map_err(|e| format!("cannot create {}: {e}", part.display()))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let schemas = Schemas {
            tf: add_schema::<FrameTransforms>(&mut writer)?,
            scene: add_schema::<SceneUpdate>(&mut writer)?,
            metrics: writer.add_schema("sb.Metrics", "jsonschema", METRICS.as_bytes()).map_err(mcap_err)?,
            blend: None,
        };
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            part,
            layout,
            visuals: model.visuals().to_vec(),
            schemas,
            rollouts: HashMap::new(),
            sequence: 0,
        })
    }

    /// Whether rollout `i` goes into this log.
    pub fn logs(&self, i: usize) -> bool {
        match self.layout {
            Layout::Single => i == 0,
            Layout::Grid(n) => i < n,
        }
    }

    /// Rollout `i`'s channels, made on first use.
    fn rollout(&mut self, i: usize) -> Result<&mut Rollout, String> {
        if !self.rollouts.contains_key(&i) {
            let (topic, frame, origin) = match self.layout {
                Layout::Single => (String::new(), String::new(), None),
                Layout::Grid(n) => {
                    let columns = (n as f64).sqrt().ceil().max(1.0) as usize;
                    let at = [(i % columns) as f32 * GRID_SPACING, (i / columns) as f32 * GRID_SPACING, 0.0];
                    (format!("/rollout_{i}"), format!("rollout_{i}/"), Some(at))
                }
            };
            let none = BTreeMap::new();
            let s = &self.schemas;
            let (tf, scene, metrics) = (s.tf, s.scene, s.metrics);
            let w = self.writer();
            let r = Rollout {
                tf: w.add_channel(tf, &format!("{topic}/tf"), "protobuf", &none).map_err(mcap_err)?,
                scene: w.add_channel(scene, &format!("{topic}/scene"), "protobuf", &none).map_err(mcap_err)?,
                metrics: w.add_channel(metrics, &format!("{topic}/metrics"), "json", &none).map_err(mcap_err)?,
                topic,
                frame,
                origin,
                blend: None,
                markers: vec![],
            };
            self.rollouts.insert(i, r);
        }
        Ok(self.rollouts.get_mut(&i).expect("inserted above"))
    }

    fn write(&mut self, channel: u16, t: f64, bytes: &[u8]) -> Result<(), String> {
        let ns = (t * 1e9).round() as u64;
        self.sequence += 1;
        let header = MessageHeader { channel_id: channel, sequence: self.sequence, log_time: ns, publish_time: ns };
        self.writer().write_to_known_channel(&header, bytes).map_err(mcap_err)
    }

    /// Rollout `i`'s robot (its visuals, locked to its link frames), scene objects and floor.
    pub fn write_scene(&mut self, i: usize, world: &World, t: f64) -> Result<(), String> {
        let floor_size = match self.layout {
            Layout::Single => 20.0,
            Layout::Grid(_) => GRID_SPACING - 0.1,
        };
        let mut entities: Vec<SceneEntity> = Vec::with_capacity(self.visuals.len() + 8);
        let r = self.rollout(i)?;
        let (prefix, channel) = (r.frame.clone(), r.scene);
        r.markers = marker_positions(world);
        for (link, visuals) in &self.visuals {
            let frame = format!("{prefix}{link}");
            let mut e = entity(&frame, &frame);
            visuals.iter().for_each(|v| add_visual(&mut e, v));
            entities.push(e);
        }
        let mut floor = entity(&format!("{prefix}world"), &format!("{prefix}floor"));
        let below = Pose::from_translation(Vector::new(0.0, 0.0, -0.005));
        cube(&mut floor, &below, [floor_size, floor_size, 0.01], FLOOR_RGBA);
        entities.push(floor);
        entities.extend(world.objects().iter().map(|o| object_entity(&prefix, &o.spec)));
        let bytes = encode(&SceneUpdate { deletions: vec![], entities })?;
        self.write(channel, t, &bytes)
    }

    /// Rollout `i`'s `world` → every URDF link and every scene object at time `t`; rewrites its
    /// scene when a goal marker moved.
    pub fn write_transforms(&mut self, i: usize, world: &World, t: f64) -> Result<(), String> {
        if marker_positions(world) != self.rollout(i)?.markers {
            self.write_scene(i, world, t)?;
        }
        let r = self.rollout(i)?;
        let (prefix, origin, channel) = (r.frame.clone(), r.origin, r.tf);
        let root = format!("{prefix}world");
        let tf = |parent: &str, child: String, p: Pose| FrameTransform {
            timestamp: Some(time(t)),
            parent_frame_id: parent.to_string(),
            child_frame_id: child,
            translation: Some(vec3(p.translation)),
            rotation: pose(&p).orientation,
        };
        let mut transforms = Vec::with_capacity(self.visuals.len() + world.objects().len() + 1);
        if let Some(at) = origin {
            transforms.push(tf("world", root.clone(), Pose::from_translation(Vector::from_array(at))));
        }
        for (link, _) in &self.visuals {
            let p = world.link_pose(link).map_err(|e| e.to_string())?;
            transforms.push(tf(&root, format!("{prefix}{link}"), p));
        }
        for (k, o) in world.objects().iter().enumerate() {
            transforms.push(tf(&root, format!("{prefix}object/{}", o.spec.name), world.object_pose(k)));
        }
        let bytes = encode(&FrameTransforms { transforms })?;
        self.write(channel, t, &bytes)
    }

    /// A blended policy's weights (skill → joint → weight) and clamped subgoals (skill → values).
    pub fn write_blend(&mut self, i: usize, t: f64, b: &BlendView) -> Result<(), String> {
        let schemas = match self.schemas.blend {
            Some(s) => s,
            None => {
                let w = self.writer();
                let s = (
                    w.add_schema("sb.BlendWeights", "jsonschema", BLEND_WEIGHTS.as_bytes()).map_err(mcap_err)?,
                    w.add_schema("sb.BlendSubgoals", "jsonschema", BLEND_SUBGOALS.as_bytes()).map_err(mcap_err)?,
                );
                *self.schemas.blend.insert(s)
            }
        };
        let (weights, subgoals) = match self.rollout(i)?.blend {
            Some(c) => c,
            None => {
                let topic = self.rollout(i)?.topic.clone();
                let none = BTreeMap::new();
                let w = self.writer();
                let c = (
                    w.add_channel(schemas.0, &format!("{topic}/blend/weights"), "json", &none).map_err(mcap_err)?,
                    w.add_channel(schemas.1, &format!("{topic}/blend/subgoals"), "json", &none).map_err(mcap_err)?,
                );
                *self.rollout(i)?.blend.insert(c)
            }
        };
        let joints = sb_sim::h1::JOINT_NAMES;
        let n = joints.len();
        let (mut w, mut g) = (serde_json::Map::new(), serde_json::Map::new());
        let mut at = 0;
        for (k, (s, &d)) in b.skills.iter().zip(b.goal_dims).enumerate() {
            let per_joint: serde_json::Map<String, Value> =
                joints.iter().enumerate().map(|(j, name)| (name.to_string(), json!(b.weights[k * n + j]))).collect();
            w.insert(s.clone(), Value::Object(per_joint));
            g.insert(s.clone(), json!(b.subgoals[at..at + d]));
            at += d;
        }
        let json_bytes = |v: Value| serde_json::to_vec(&v).map_err(|e| e.to_string());
        self.write(weights, t, &json_bytes(Value::Object(w))?)?;
        self.write(subgoals, t, &json_bytes(Value::Object(g))?)
    }

    /// Scalars of one control step of rollout `i`.
    pub fn write_metrics(&mut self, i: usize, t: f64, values: &[(&str, f64)]) -> Result<(), String> {
        let map: serde_json::Map<String, Value> = values.iter().map(|(k, v)| (k.to_string(), json!(v))).collect();
        let channel = self.rollout(i)?.metrics;
        let bytes = serde_json::to_vec(&Value::Object(map)).map_err(|e| e.to_string())?;
        self.write(channel, t, &bytes)
    }

    fn writer(&mut self) -> &mut mcap::Writer<BufWriter<File>> {
        self.writer.as_mut().expect("written after finish")
    }

    /// Writes the summary and footer, flushes, and moves the log to its path.
    pub fn finish(mut self) -> Result<(), String> {
        let mut writer = self.writer.take().expect("finished once");
        let written = |e: std::io::Error| format!("cannot write {}: {e}", self.part.display());
        let done = writer
            .finish()
            .map_err(mcap_err)
            .and_then(|_| writer.into_inner().into_inner().map_err(|e| written(e.into_error())))
            .and_then(|file| file.sync_all().map_err(written))
            .and_then(|_| {
                std::fs::rename(&self.part, &self.path)
                    .map_err(|e| format!("cannot move the log to {}: {e}", self.path.display()))
            });
        if done.is_err() {
            let _ = std::fs::remove_file(&self.part);
        }
        done
    }
}

impl Drop for McapLog {
    /// A log that was not finished (an error stopped the evaluation) leaves no file behind.
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.part);
        }
    }
}

/// `<path>.part`: where a file is written before it is complete.
pub fn part_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".part");
    path.with_file_name(name)
}
