//! One error type for the simulator; every failure a user can cause ends here, never in a panic.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("cannot read robot file {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("malformed URDF {path}: {message}")]
    MalformedUrdf { path: PathBuf, message: String },
    #[error("URDF {path} has no joint named `{joint}` (the H1 needs all 19 actuated joints)")]
    MissingJoint { path: PathBuf, joint: String },
    #[error("joint `{joint}` in {path} is {kind}, but an actuated H1 joint must be revolute")]
    NotRevolute { path: PathBuf, joint: String, kind: String },
    #[error("URDF {path}: {message}")]
    InvalidRobot { path: PathBuf, message: String },
    #[error("unknown link or frame `{0}`")]
    UnknownLink(String),
    #[error("invalid simulator setting: {0}")]
    Config(String),
    /// A task declaration (`envs::declared`) that is refused: what is wrong, where.
    #[error("task declaration: {0}")]
    Declaration(String),
    /// An evaluation that cannot run as asked: a policy that does not fit the env, a protocol for
    /// another env, an observer that failed. The message says it all.
    #[error("{0}")]
    Evaluation(String),
    /// A batch too large for this machine's memory (refused before allocating it).
    #[error("not enough memory: {0}")]
    Memory(String),
    #[error("env index {index} out of range (num_envs = {num_envs})")]
    EnvIndex { index: usize, num_envs: usize },
    #[error("{what} must have length {expected}, got {got}")]
    Length { what: &'static str, expected: usize, got: usize },
    #[error("action of env {env} is NaN or infinite (joint {joint}, {joint_name}); nothing was stepped")]
    NonFiniteAction { env: usize, joint: usize, joint_name: &'static str },
    #[error("non-finite value in {what} at index {index}")]
    NonFinite { what: &'static str, index: usize },
}

pub type Result<T> = std::result::Result<T, SimError>;
