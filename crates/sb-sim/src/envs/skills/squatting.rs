//! Squatting: the pelvis to a target height.

use crate::scene::SceneSpec;

use super::super::goals::{self, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, SkillSpec, REGULARISATION};

const REWARDS: &[RewardTerm] = &[
    term("squatting", 5.0, r::squatting),
    term("feet_distance", 0.5, r::feet_distance),
    term("default_joint_pos", 0.5, r::default_joint_pos),
    term("upper_body_pos", 1.0, r::upper_body_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

pub const SPEC: SkillSpec = SkillSpec {
    env: EnvSpec {
        name: "h1_squatting",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "elbow", "hip", "knee"],
        penalize_on: &[],
        goal_dim: 1,
        goal_period_s: (1.0, 1.0),
        episode_s: 24.0,
        gait: false,
        clock_dim: 0,
        scene: SceneSource::Code(SceneSpec::empty),
        sample_goal: GoalSampler::Code(|rng, _, _| goals::sample_height(rng)),
        eval: EvalProtocol {
            episode_s: 8.0,
            goal_period_s: None,
            metric: Metric::AtGoalSwitches {
                error: metrics::base_height_error,
                describe: "|z_root − z*| at target switches (m)",
            },
        },
    },
    goal_from_raw: |g| Goal::Height { z: g[0] },
    subgoal_clamp: (-1.0, 1.0),
    practice_scene: None,
};
