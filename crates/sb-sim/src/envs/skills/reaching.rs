//! Reaching: both wrists to world-frame targets, standing (or taking over from walking).

use crate::scene::SceneSpec;
use crate::Vector;

use super::super::goals::{self, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::spec::{term, EnvSpec, EvalProtocol, GoalSampler, SceneSource, SkillSpec, REGULARISATION};
use super::super::tasks::box_push;

const REWARDS: &[RewardTerm] = &[
    term("wrist_pos", 5.0, r::wrist_pos),
    term("wrist_pos_fine", 2.0, r::wrist_pos_fine),
    term("feet_distance", 0.5, r::feet_distance),
    term("default_joint_pos", 0.5, r::default_joint_pos),
    term("upper_body_pos", 0.5, r::torso_pos),
    term("orientation", 1.0, r::orientation),
    REGULARISATION[0],
    REGULARISATION[1],
    REGULARISATION[2],
];

pub const SPEC: SkillSpec = SkillSpec {
    env: EnvSpec {
        name: "h1_reaching",
        rewards: REWARDS,
        terminate_on: &["pelvis", "torso", "shoulder", "elbow"],
        penalize_on: &[],
        goal_dim: 6,
        // Deviation: targets last 1–4 s (official: 1 s): in the tasks reaching holds one target
        // for up to 5 s; evaluation keeps the official 1-s switches (docs/deviations.md).
        goal_period_s: (1.0, 4.0),
        episode_s: 24.0,
        gait: false,
        clock_dim: 0,
        scene: SceneSource::Code(SceneSpec::empty),
        sample_goal: GoalSampler::Code(goals::sample_wrists),
        eval: EvalProtocol {
            episode_s: 8.0,
            goal_period_s: Some((1.0, 1.0)),
            metric: Metric::AtGoalSwitches {
                error: metrics::wrist_error,
                describe: "mean per-axis wrist error at target switches (m)",
            },
        },
    },
    goal_from_raw: |g| Goal::Wrists { target: [Vector::new(g[0], g[1], g[2]), Vector::new(g[3], g[4], g[5])] },
    subgoal_clamp: (-1.0, 1.0),
    // In front of BoxPush's table and cube (`reach_scene_prob`), so that reaching learns to push.
    practice_scene: Some(&box_push::PRACTICE_SCENE),
};
