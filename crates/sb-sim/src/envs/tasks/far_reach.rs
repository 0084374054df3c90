//! FarReach (docs/reference.md §3.1): both wrists to targets up to ~2.25 m away: walk, then reach.

use crate::scene::{ObjectKind, ObjectSpec, SceneSpec, Shape};
use crate::{Pose, Vector};

use super::super::goals;
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, TaskSpec};

// The task reward every learned row trains on (docs/rl-blender.md): the official exp(−4·e), which
// still slopes a metre away, plus a multi-scale term that keeps a slope down to millimetres, plus 1
// per second alive (a fall costs what the rest of the episode would have earned). Task rewards
// carry no regularisation terms, as the official tasks. `wrist_pos_fine` (reaching's sharp
// exp(−20·e)) is off (`--env reward_scale.wrist_pos_fine=5` turns it on).
const REWARDS: &[RewardTerm] = &[
    term("wrist_pos", 5.0, r::wrist_pos),
    term("wrist_pos_fine", 0.0, r::wrist_pos_fine),
    term("wrist_pos_multiscale", 5.0, r::wrist_pos_multiscale),
    term("alive", 1.0, r::alive),
];

/// Open floor and a marker for each wrist target (drawn only).
fn scene() -> SceneSpec {
    let marker = |name: &str, color: [f32; 4]| ObjectSpec {
        name: name.into(),
        shape: Shape::Sphere { radius: 0.04 },
        kind: ObjectKind::Marker,
        pose: Pose::from_translation(Vector::new(0.3, 0.0, 1.0)),
        friction: 0.0,
        color,
    };
    SceneSpec {
        name: "far_reach".into(),
        objects: vec![marker("left_target", [0.9, 0.2, 0.2, 0.8]), marker("right_target", [0.2, 0.3, 0.9, 0.8])],
    }
}

pub const SPEC: TaskSpec = TaskSpec {
    describe: "Both wrists to targets up to ~2.25 m away: walk, then reach.",
    env: EnvSpec {
        name: "far_reach",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "elbow"],
        penalize_on: &[],
        goal_dim: 6,
        // A new far target every 10 s.
        goal_period_s: (10.0, 10.0),
        episode_s: 24.0,
        gait: false,
        clock_dim: 2,
        scene: SceneSource::Code(scene),
        sample_goal: GoalSampler::Code(|rng, anchors, _| goals::sample_far_wrists(rng, anchors)),
        // A new far target every 5 s, five per rollout (official: 2000-s episodes).
        eval: EvalProtocol {
            episode_s: 25.0,
            goal_period_s: Some((5.0, 5.0)),
            metric: Metric::AtGoalSwitches {
                error: metrics::wrist_error,
                describe: "mean per-axis wrist error at target switches, every 5 s (m)",
            },
        },
    },
    skills: &["h1_walking", "h1_reaching"],
    // The goal block is reaching's own: wrist − target for both wrists, in the heading frame.
    goal_passthrough: Some(("h1_reaching", 0, 6)),
    mirror: None,
    gated_skill: None,
};
