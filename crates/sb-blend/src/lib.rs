//! sb-blend: frozen SkillBlender policies in Rust.
//!
//! - [`policy`]: the exported format (`policy.safetensors` + `policy.json`, docs/policy-format.md),
//!   loaded and checked;
//! - [`mlp`]: the forward pass (observation normaliser, linear layers, ELU) for batches of 1 to
//!   thousands, in row blocks split over threads; portable matrix-vector and GEMM paths;
//! - [`packed`]: the AVX-512 dense-layer kernel with weights packed at load time (used by `mlp`
//!   where the CPU has it);
//! - [`blend`]: the blender composition over frozen skills, and a task's exported blender;
//! - [`mirror`]: episodes run as their mirror image (BoxPush pushes to the left);
//! - [`memory`]: a blender that remembers its episode's start and time;
//! - [`gate`]: a subgoal switched between per-mode candidates by a learnt gate;
//! - [`scripted`]: a hand-written blender per task over the shipped skills (the skills' ceiling
//!   check);
//! - [`eval`]: rollouts under the evaluation protocol with the paper's metrics;
//! - [`mcap_log`]: MCAP logs for Foxglove.

pub mod blend;
pub mod eval;
pub mod gate;
pub mod hold;
pub mod mcap_log;
pub mod memory;
pub mod mirror;
pub mod mlp;
pub mod packed;
pub mod policy;
pub mod scripted;

pub use blend::{BlendSkill, BlendTrace, BlendedPolicy, Blender, Weighting};
pub use mirror::{EpisodeMirror, MirrorRule};
pub use mlp::Mlp;
pub use policy::{Policy, PolicyError, PolicyMeta};
pub use scripted::ScriptedBlender;
