//! BoxPush (reference spec §3.2): push a 1 kg cube across a table to a goal.

use crate::scene::SceneSpec;
use crate::Vector;

use super::super::goals::{Anchors, CommandRanges, Goal};
use super::super::metrics::{self, Metric};
use super::super::rewards::{self as r, RewardTerm};
use super::super::rng::Rng;
use super::super::spec::{term, EnvSpec, EvalProtocol, TaskSpec};

const REWARDS: &[RewardTerm] =
    &[term("box_pos", 5.0, r::box_pos), term("wrist_box_distance", 5.0, r::wrist_box_distance)];

/// The cube starts at the near edge of the table, centred ±0.3 m; its goal up to 0.1 m further
/// and ±0.5 m sideways.
fn sample_goal(rng: &mut Rng, _: &Anchors, _: &CommandRanges) -> Goal {
    let spawn = Vector::new(1.0 + rng.uniform(-0.45, -0.35), rng.uniform(-0.3, 0.3), 1.05);
    let target = spawn + Vector::new(rng.uniform(0.0, 0.1), rng.uniform(-0.5, 0.5), 0.0);
    Goal::Box { spawn, target }
}

pub const SPEC: TaskSpec = TaskSpec {
    env: EnvSpec {
        name: "box_push",
        rewards: REWARDS,
        // Elbows may touch the table.
        terminate_on: &["pelvis", "torso", "shoulder"],
        penalize_on: &[],
        goal_dim: 9,
        // One goal per episode.
        goal_period_s: (f32::INFINITY, f32::INFINITY),
        episode_s: 8.0,
        gait: false,
        clock_dim: 2,
        scene: SceneSpec::box_push,
        sample_goal,
        eval: EvalProtocol {
            episode_s: 2.5,
            goal_period_s: None,
            metric: Metric::AtEnd {
                error: metrics::box_error,
                describe: "mean per-axis |box − goal| at the end of the rollout (m)",
            },
        },
    },
    skills: &["h1_walking", "h1_reaching"],
};
