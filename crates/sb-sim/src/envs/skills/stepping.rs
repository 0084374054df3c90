//! Stepping: both feet to planar targets.

use crate::scene::SceneSpec;

use super::super::goals::{self, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, SkillSpec, REGULARISATION};

const REWARDS: &[RewardTerm] = &[
    term("feet_pos", 5.0, r::feet_pos),
    term("upper_body_pos", 0.5, r::upper_body_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

pub const SPEC: SkillSpec = SkillSpec {
    env: EnvSpec {
        name: "h1_stepping",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "elbow", "hip", "knee"],
        penalize_on: &[],
        goal_dim: 4,
        goal_period_s: (1.0, 1.0),
        episode_s: 24.0,
        gait: false,
        clock_dim: 0,
        scene: SceneSource::Code(SceneSpec::empty),
        sample_goal: GoalSampler::Code(|rng, anchors, _| goals::sample_feet(rng, anchors)),
        eval: EvalProtocol {
            episode_s: 8.0,
            goal_period_s: None,
            metric: Metric::AtGoalSwitches {
                error: metrics::foot_error,
                describe: "mean per-axis foot xy error at target switches (m)",
            },
        },
    },
    goal_from_raw: |g| Goal::Feet { target: [[g[0], g[1]], [g[2], g[3]]] },
    subgoal_clamp: (-1.0, 1.0),
    practice_scene: None,
};
