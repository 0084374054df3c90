//! MCAP logs that Foxglove opens as a 3D robot with plots: JSON messages under the standard
//! Foxglove schema names (docs/foxglove.md).
//!
//! - `/tf` (`foxglove.FrameTransforms`), every control step: `world` → every robot link;
//! - `/scene` (`foxglove.SceneUpdate`), once: each link's collision boxes, locked to its frame, and
//!   the floor;
//! - `/metrics` (`sb.Metrics`), every control step: reward terms, task error, torque, power, base
//!   height;
//! - `/blend/weights` and `/blend/subgoals` (`sb.BlendWeights`, `sb.BlendSubgoals`), every control
//!   step of a blended policy: each skill's per-joint weight, and its clamped subgoal.
//!
//! Scene objects (tables, boxes, goal markers) get a frame of their own in `/tf` and a shape in
//! `/scene`, which is rewritten whenever a marker moves (a new goal).
//!
//! The log is written to `<path>.part` and renamed to `<path>` by [`McapLog::finish`]: a file at
//! `<path>` is always complete (footer and summary), whatever stopped the writer.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::eval::BlendView;
use mcap::records::MessageHeader;
use sb_sim::scene::{ObjectKind, ObjectSpec, Shape};
use sb_sim::{Pose, World};
use serde_json::{json, Value};

const FRAME_TRANSFORMS: &str = r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{"transforms":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object"},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object"},"rotation":{"type":"object"}}}}}}"#;
const SCENE_UPDATE: &str = r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array"}}}"#;
const METRICS: &str = r#"{"title":"sb.Metrics","type":"object","additionalProperties":{"type":"number"}}"#;
const BLEND_WEIGHTS: &str = r#"{"title":"sb.BlendWeights","type":"object","additionalProperties":{"type":"object","additionalProperties":{"type":"number"}}}"#;
const BLEND_SUBGOALS: &str =
    r#"{"title":"sb.BlendSubgoals","type":"object","additionalProperties":{"type":"array","items":{"type":"number"}}}"#;

pub struct McapLog {
    /// Taken by `finish`.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// Where the finished log goes, and the `.part` file written until then.
    path: PathBuf,
    part: PathBuf,
    tf: u16,
    scene: u16,
    metrics: u16,
    /// Blend channels, added on the first blended step (a skill's log has none).
    blend: Option<(u16, u16)>,
    sequence: u32,
    /// Marker poses of the last scene written (a change rewrites the scene).
    markers: Vec<[f32; 3]>,
}

fn time(t: f64) -> Value {
    let ns = (t * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn pose(p: &Pose) -> Value {
    let (t, r) = (p.translation, p.rotation);
    json!({"position": {"x": t.x, "y": t.y, "z": t.z}, "orientation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w}})
}

fn cube(p: &Pose, size: [f32; 3], rgba: [f32; 4]) -> Value {
    json!({"pose": pose(p), "size": {"x": size[0], "y": size[1], "z": size[2]},
           "color": {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]}})
}

fn entity(frame: &str, id: &str, cubes: Vec<Value>) -> Value {
    json!({"timestamp": time(0.0), "frame_id": frame, "id": id, "lifetime": {"sec": 0, "nsec": 0},
           "frame_locked": true, "metadata": [], "arrows": [], "cubes": cubes, "spheres": [],
           "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": []})
}

/// A scene object's shape, locked to its own frame `object/<name>`.
fn object_entity(spec: &ObjectSpec) -> Value {
    let frame = format!("object/{}", spec.name);
    let mut e = entity(&frame, &frame, vec![]);
    match spec.shape {
        Shape::Cuboid { half_extents: h } => {
            e["cubes"] = json!([cube(&Pose::IDENTITY, [2.0 * h.x, 2.0 * h.y, 2.0 * h.z], spec.color)]);
        }
        Shape::Sphere { radius } => {
            let c = spec.color;
            e["spheres"] = json!([{"pose": pose(&Pose::IDENTITY), "size": {"x": 2.0 * radius, "y": 2.0 * radius, "z": 2.0 * radius},
                                   "color": {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}}]);
        }
    }
    e
}

fn marker_positions(world: &World) -> Vec<[f32; 3]> {
    (0..world.objects().len())
        .filter(|&i| world.objects()[i].spec.kind == ObjectKind::Marker)
        .map(|i| world.object_pose(i).translation.to_array())
        .collect()
}

impl McapLog {
    pub fn create(path: &Path) -> Result<Self, String> {
        let part = part_path(path);
        let file = File::create(&part).map_err(|e| format!("cannot create {}: {e}", part.display()))?;
        let err = |e: mcap::McapError| format!("mcap: {e}");
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(BufWriter::new(file))
            .map_err(err)?;
        let none = BTreeMap::new();
        let s_tf =
            writer.add_schema("foxglove.FrameTransforms", "jsonschema", FRAME_TRANSFORMS.as_bytes()).map_err(err)?;
        let s_scene = writer.add_schema("foxglove.SceneUpdate", "jsonschema", SCENE_UPDATE.as_bytes()).map_err(err)?;
        let s_metrics = writer.add_schema("sb.Metrics", "jsonschema", METRICS.as_bytes()).map_err(err)?;
        let tf = writer.add_channel(s_tf, "/tf", "json", &none).map_err(err)?;
        let scene = writer.add_channel(s_scene, "/scene", "json", &none).map_err(err)?;
        let metrics = writer.add_channel(s_metrics, "/metrics", "json", &none).map_err(err)?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            part,
            tf,
            scene,
            metrics,
            blend: None,
            sequence: 0,
            markers: vec![],
        })
    }

    fn write(&mut self, channel: u16, t: f64, msg: &Value) -> Result<(), String> {
        let ns = (t * 1e9).round() as u64;
        self.sequence += 1;
        let header = MessageHeader { channel_id: channel, sequence: self.sequence, log_time: ns, publish_time: ns };
        let bytes = serde_json::to_vec(msg).map_err(|e| e.to_string())?;
        self.writer().write_to_known_channel(&header, &bytes).map_err(|e| format!("mcap: {e}"))
    }

    /// The robot's collision boxes, each locked to its link frame, the scene objects and the floor.
    pub fn write_scene(&mut self, world: &World, t: f64) -> Result<(), String> {
        let robot = world.robot();
        let colliders = &world.physics().colliders;
        let mut per_body: Vec<Vec<Value>> = vec![vec![]; robot.bodies.len()];
        for (&handle, &body) in &robot.collider_body {
            let c = &colliders[handle];
            if let Some(b) = c.shape().as_cuboid() {
                let h = b.half_extents;
                let local = c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
                per_body[body].push(cube(&local, [2.0 * h.x, 2.0 * h.y, 2.0 * h.z], [0.7, 0.72, 0.78, 1.0]));
            }
        }
        let mut entities: Vec<Value> = robot
            .bodies
            .iter()
            .zip(per_body)
            .filter(|(_, cubes)| !cubes.is_empty())
            .map(|((name, _), cubes)| entity(name, name, cubes))
            .collect();
        let floor = Pose::from_translation(sb_sim::Vector::new(0.0, 0.0, -0.005));
        entities.push(entity("world", "floor", vec![cube(&floor, [20.0, 20.0, 0.01], [0.35, 0.38, 0.4, 1.0])]));
        entities.extend(world.objects().iter().map(|o| object_entity(&o.spec)));
        self.markers = marker_positions(world);
        self.write(self.scene, t, &json!({"deletions": [], "entities": entities}))
    }

    /// `world` → every robot link and every scene object, at time `t`; rewrites the scene when a
    /// goal marker moved.
    pub fn write_transforms(&mut self, world: &World, t: f64) -> Result<(), String> {
        if marker_positions(world) != self.markers {
            self.write_scene(world, t)?;
        }
        let tf = |child: String, p: Pose| {
            let (tr, r) = (p.translation, p.rotation);
            json!({"timestamp": time(t), "parent_frame_id": "world", "child_frame_id": child,
                   "translation": {"x": tr.x, "y": tr.y, "z": tr.z},
                   "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w}})
        };
        let mut transforms: Vec<Value> = world
            .robot()
            .bodies
            .iter()
            .map(|(name, _)| tf(name.clone(), world.link_pose(name).expect("robot body")))
            .collect();
        for (i, o) in world.objects().iter().enumerate() {
            transforms.push(tf(format!("object/{}", o.spec.name), world.object_pose(i)));
        }
        self.write(self.tf, t, &json!({"transforms": transforms}))
    }

    /// A blended policy's weights (skill → joint → weight) and clamped subgoals (skill → values).
    pub fn write_blend(&mut self, t: f64, b: &BlendView) -> Result<(), String> {
        let (weights, subgoals) = match self.blend {
            Some(c) => c,
            None => {
                let err = |e: mcap::McapError| format!("mcap: {e}");
                let none = BTreeMap::new();
                let w = self.writer();
                let s_w = w.add_schema("sb.BlendWeights", "jsonschema", BLEND_WEIGHTS.as_bytes()).map_err(err)?;
                let s_g = w.add_schema("sb.BlendSubgoals", "jsonschema", BLEND_SUBGOALS.as_bytes()).map_err(err)?;
                let c = (
                    w.add_channel(s_w, "/blend/weights", "json", &none).map_err(err)?,
                    w.add_channel(s_g, "/blend/subgoals", "json", &none).map_err(err)?,
                );
                *self.blend.insert(c)
            }
        };
        let joints = sb_sim::h1::JOINT_NAMES;
        let n = joints.len();
        let (mut w, mut g) = (serde_json::Map::new(), serde_json::Map::new());
        let mut at = 0;
        for (i, (s, &d)) in b.skills.iter().zip(b.goal_dims).enumerate() {
            let per_joint: serde_json::Map<String, Value> =
                joints.iter().enumerate().map(|(j, name)| (name.to_string(), json!(b.weights[i * n + j]))).collect();
            w.insert(s.clone(), Value::Object(per_joint));
            g.insert(s.clone(), json!(b.subgoals[at..at + d]));
            at += d;
        }
        self.write(weights, t, &Value::Object(w))?;
        self.write(subgoals, t, &Value::Object(g))
    }

    /// Scalars of one control step.
    pub fn write_metrics(&mut self, t: f64, values: &[(&str, f64)]) -> Result<(), String> {
        let map: serde_json::Map<String, Value> = values.iter().map(|(k, v)| (k.to_string(), json!(v))).collect();
        self.write(self.metrics, t, &Value::Object(map))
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
            .map_err(|e| format!("mcap: {e}"))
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
