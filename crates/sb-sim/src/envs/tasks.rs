//! High-level tasks of SkillBench (reference spec §3): scene, goal, terminations and reward terms.
//! A task env is the skill env machinery with a scene and a task goal; the blender (Python, and
//! `sb-blend` in Rust) drives frozen skills in it.

use crate::scene::SceneSpec;
use crate::Vector;

use super::goals::{self, Anchors, Goal};
use super::rewards::{self as r, RewardTerm};
use super::rng::Rng;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Task {
    /// Both wrists to targets up to ~2.25 m away: walk, then reach.
    FarReach,
    /// Push a 1 kg cube across a table to a goal.
    BoxPush,
}

const fn term(name: &'static str, scale: f32, f: r::RewardFn) -> RewardTerm {
    RewardTerm { name, scale, f }
}

// Task rewards carry no regularisation terms, as the official tasks (spec §3).
const FAR_REACH: &[RewardTerm] = &[term("wrist_pos", 5.0, r::wrist_pos)];
const BOX_PUSH: &[RewardTerm] =
    &[term("box_pos", 5.0, r::box_pos), term("wrist_box_distance", 5.0, r::wrist_box_distance)];

/// Where the cube starts (spec §3.2): the near edge of the table, centred ±0.3 m.
fn sample_box_spawn(rng: &mut Rng) -> Vector {
    Vector::new(1.0 + rng.uniform(-0.45, -0.35), rng.uniform(-0.3, 0.3), 1.05)
}

impl Task {
    pub const ALL: [Task; 2] = [Task::FarReach, Task::BoxPush];

    pub fn name(self) -> &'static str {
        match self {
            Task::FarReach => "far_reach",
            Task::BoxPush => "box_push",
        }
    }

    /// Skills the blender composes, in blend order (spec §3 table).
    pub fn skills(self) -> &'static [&'static str] {
        &["h1_walking", "h1_reaching"]
    }

    pub fn rewards(self) -> &'static [RewardTerm] {
        match self {
            Task::FarReach => FAR_REACH,
            Task::BoxPush => BOX_PUSH,
        }
    }

    pub fn terminate_on(self) -> &'static [&'static str] {
        match self {
            Task::FarReach => &["pelvis", "torso", "shoulder", "elbow"],
            // Elbows may touch the table.
            Task::BoxPush => &["pelvis", "torso", "shoulder"],
        }
    }

    pub fn scene(self) -> SceneSpec {
        match self {
            Task::FarReach => SceneSpec::far_reach(),
            Task::BoxPush => SceneSpec::box_push(),
        }
    }

    /// Training episode length (evaluation overrides it, spec §5.1).
    pub fn episode_s(self) -> f32 {
        match self {
            Task::FarReach => 24.0,
            Task::BoxPush => 8.0,
        }
    }

    /// FarReach: a new far target every 10 s; BoxPush: one goal per episode.
    pub fn goal_period_s(self) -> (f32, f32) {
        match self {
            Task::FarReach => (10.0, 10.0),
            Task::BoxPush => (f32::INFINITY, f32::INFINITY),
        }
    }

    pub fn goal_dim(self) -> usize {
        match self {
            Task::FarReach => 6,
            Task::BoxPush => 9,
        }
    }

    pub fn sample_goal(self, rng: &mut Rng, anchors: &Anchors) -> Goal {
        match self {
            Task::FarReach => goals::sample_far_wrists(rng, anchors),
            Task::BoxPush => {
                let spawn = sample_box_spawn(rng);
                let target = spawn + Vector::new(rng.uniform(0.0, 0.1), rng.uniform(-0.5, 0.5), 0.0);
                Goal::Box { spawn, target }
            }
        }
    }
}
