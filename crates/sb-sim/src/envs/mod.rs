//! Goal-conditioned skill environments (docs/reference.md §2) and the high-level task environments
//! (§3): goals, observations, named reward terms, terminations, resets and domain randomisation,
//! batched for training.

pub mod config;
pub mod context;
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

/// Names of every env `make` accepts.
pub fn list_envs() -> Vec<&'static str> {
    EnvKind::all().iter().map(|k| k.name()).collect()
}
