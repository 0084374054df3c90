//! Goal-conditioned skill environments (docs/reference.md §2) and the high-level task environments
//! (§3): goals, observations, named reward terms, terminations, resets and domain randomisation,
//! batched for training.

pub mod config;
pub mod context;
pub mod declared;
pub mod env;
pub mod goals;
pub mod kind;
pub mod metrics;
pub mod rewards;
pub mod rng;
pub mod skills;
pub mod spec;
pub mod tasks;
pub mod vec_env;

pub use config::EnvConfig;
pub use env::{obs_layout, Env, StepResult, Termination, PROPRIO_DIM};
pub use goals::Goal;
pub use kind::EnvKind;
pub use metrics::Metric;
pub use skills::Skill;
pub use spec::{EnvSpec, EvalProtocol, SkillSpec, TaskSpec};
pub use tasks::Task;
pub use vec_env::{Buffers, OwnedBuffers, VecEnv};

/// Every scene by name, for command lines: `empty` and each env's scene, each once (the envs
/// own their scenes; scene.rs only describes them).
pub fn scenes() -> Vec<crate::SceneSpec> {
    let mut out = vec![crate::SceneSpec::empty()];
    for kind in EnvKind::all() {
        let scene = kind.scene();
        if !out.iter().any(|s| s.name == scene.name) {
            out.push(scene);
        }
    }
    out
}

/// The scene called `name` ([`scenes`]).
pub fn scene_by_name(name: &str) -> Option<crate::SceneSpec> {
    scenes().into_iter().find(|s| s.name == name)
}

/// Names of every env `make` accepts.
pub fn list_envs() -> Vec<&'static str> {
    EnvKind::all().iter().map(|k| k.name()).collect()
}
