//! Loading an exported policy directory: `policy.json` (sidecar) + `policy.safetensors` (weights).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};
use serde::Deserialize;

use crate::mlp::{Dense, Mlp};

pub const FORMAT: &str = "skillblender-policy/1";

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("missing policy file {0}")]
    Missing(PathBuf),
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// `--policy scripted` for a task that has no script.
    #[error("{0}")]
    NoScript(String),
    #[error("corrupted sidecar {path}: {message}")]
    Sidecar { path: PathBuf, message: String },
    #[error("corrupted weights {path}: {message}")]
    Weights { path: PathBuf, message: String },
}

#[derive(Clone, Debug, Default, Deserialize)]
pub struct Training {
    pub iterations: u64,
    pub env_steps: u64,
    pub git_commit: Option<String>,
}

/// One frozen skill of a blender export, stored under the blender's directory.
#[derive(Clone, Debug, Deserialize)]
pub struct BlendSkillMeta {
    pub name: String,
    /// Relative to the blender's directory.
    pub dir: String,
    pub goal_dim: usize,
    pub low: f32,
    pub high: f32,
}

/// The `blend` section of a blender's sidecar: how its output drives the frozen skills.
#[derive(Clone, Debug, Deserialize)]
pub struct BlendMeta {
    pub skills: Vec<BlendSkillMeta>,
    /// `per_joint` or `scalar`.
    pub weighting: String,
    pub task_goal_dim: usize,
    pub num_joints: usize,
    /// Which episodes the blender runs in the mirror (`left_pushes`, crate::mirror); none if absent.
    #[serde(default)]
    pub mirror: Option<String>,
    /// `true` marked a blender that read its own previous output, no longer supported: read only
    /// to refuse such a policy (false if absent).
    #[serde(default)]
    pub feedback: bool,
    /// Its network also reads what it remembers of the episode (crate::memory); none if absent.
    #[serde(default)]
    pub memory: Option<MemoryMeta>,
    /// One skill's subgoal is a gated mix of per-mode candidates (crate::gate); none if absent.
    #[serde(default)]
    pub gate: Option<GateMeta>,
    /// The blender decides every `hold` control steps and its output is held in between
    /// (crate::hold; trained so by `sb-train task`); 1 if absent.
    #[serde(default = "one_step")]
    pub hold: usize,
    /// Joints whose targets the network sets as residuals around their positions (crate::blend::Posture);
    /// none if absent.
    #[serde(default)]
    pub posture: Option<crate::blend::Posture>,
}

fn one_step() -> usize {
    1
}

/// `blend.memory`: the network reads [the task goal block at the episode's first step | the
/// time into the episode / `horizon_s`, at most 1] after the task observation.
#[derive(Clone, Debug, Deserialize)]
pub struct MemoryMeta {
    pub horizon_s: f32,
}

/// `blend.gate`: the network's output ends with `modes` candidate offsets to `skill`'s subgoal
/// (mode-major) and `modes` gate logits; the subgoal is its plain block plus the softmax-weighted
/// candidates.
#[derive(Clone, Debug, Deserialize)]
pub struct GateMeta {
    pub skill: String,
    pub modes: usize,
}

/// The sidecar (docs/policy-format.md).
#[derive(Clone, Debug, Deserialize)]
pub struct PolicyMeta {
    pub format: String,
    pub env: String,
    pub obs_dim: usize,
    pub action_dim: usize,
    pub obs_layout: BTreeMap<String, [usize; 2]>,
    pub action_scale: f32,
    pub policy_dt: f32,
    pub layers: Vec<usize>,
    pub activation: String,
    pub normalizer_eps: f32,
    #[serde(default)]
    pub training: Training,
    /// Present for a task's blender policy only.
    #[serde(default)]
    pub blend: Option<BlendMeta>,
}

#[derive(Clone, Debug)]
pub struct Policy {
    pub meta: PolicyMeta,
    pub mlp: Mlp,
}

fn read(path: &Path) -> Result<Vec<u8>, PolicyError> {
    if !path.is_file() {
        return Err(PolicyError::Missing(path.to_path_buf()));
    }
    std::fs::read(path).map_err(|source| PolicyError::Io { path: path.to_path_buf(), source })
}

impl Policy {
    /// Loads and checks a policy directory.
    pub fn load(dir: impl AsRef<Path>) -> Result<Self, PolicyError> {
        let dir = dir.as_ref();
        let meta_path = dir.join("policy.json");
        let weights_path = dir.join("policy.safetensors");
        let meta_bytes = read(&meta_path)?;
        let weights = read(&weights_path)?;
        let sidecar = |message: String| PolicyError::Sidecar { path: meta_path.clone(), message };
        let meta: PolicyMeta = serde_json::from_slice(&meta_bytes).map_err(|e| sidecar(e.to_string()))?;
        if meta.format != FORMAT {
            return Err(sidecar(format!("format is `{}`, expected `{FORMAT}`", meta.format)));
        }
        if meta.activation != "elu" {
            return Err(sidecar(format!("activation `{}` is not supported (only elu)", meta.activation)));
        }
        if meta.blend.as_ref().is_some_and(|b| b.feedback) {
            return Err(sidecar(
                "blend.feedback: a blender that reads its own previous output is no longer supported".into(),
            ));
        }
        if !(meta.normalizer_eps.is_finite() && meta.normalizer_eps >= 0.0) {
            return Err(sidecar(format!("normalizer_eps must be finite and ≥ 0, got {}", meta.normalizer_eps)));
        }
        let l = &meta.layers;
        if l.len() < 2 || l[0] != meta.obs_dim || l[l.len() - 1] != meta.action_dim || l.contains(&0) {
            return Err(sidecar(format!(
                "layers {l:?} do not match obs_dim {} / action_dim {}",
                meta.obs_dim, meta.action_dim
            )));
        }

        let bad = |message: String| PolicyError::Weights { path: weights_path.clone(), message };
        let st = SafeTensors::deserialize(&weights).map_err(|e| bad(e.to_string()))?;
        let tensor = |name: &str, shape: &[usize]| -> Result<Vec<f32>, PolicyError> {
            let t = st.tensor(name).map_err(|_| bad(format!("lacks tensor {name}")))?;
            if t.dtype() != Dtype::F32 {
                return Err(bad(format!("{name} is {:?}, expected F32", t.dtype())));
            }
            if t.shape() != shape {
                return Err(bad(format!("{name} has shape {:?}, sidecar says {shape:?}", t.shape())));
            }
            let v: Vec<f32> = t.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            // A NaN or inf weight makes every action that depends on it meaningless: refuse the file.
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(format!("tensor {name} holds a non-finite value ({} at index {i})", v[i])));
            }
            Ok(v)
        };
        let mean = tensor("normalizer.mean", &[l[0]])?;
        let std = tensor("normalizer.std", &[l[0]])?;
        let mut layers = vec![];
        for i in 0..l.len() - 1 {
            let w = tensor(&format!("mlp.{}.weight", 2 * i), &[l[i + 1], l[i]])?;
            let b = tensor(&format!("mlp.{}.bias", 2 * i), &[l[i + 1]])?;
            layers.push(Dense::new(l[i], l[i + 1], w, b));
        }
        if let Some(i) = std.iter().position(|s| !(*s + meta.normalizer_eps > 0.0)) {
            return Err(bad(format!(
                "tensor normalizer.std + normalizer_eps must be positive (index {i}: {})",
                std[i]
            )));
        }
        let mlp = Mlp::new(mean, std, meta.normalizer_eps, layers);
        Ok(Self { meta, mlp })
    }

    /// Actions for `batch` observations (row-major).
    pub fn act(&self, obs: &[f32], batch: usize, actions: &mut [f32]) {
        self.mlp.forward(obs, batch, actions);
    }
}
