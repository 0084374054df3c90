//! The declarative spec of one env: everything that differs between skills and tasks, as one
//! value per env (`skills/<skill>.rs`, `tasks/<task>.rs`), registered once in `Skill::spec` /
//! `Task::spec`. The code that runs envs reads these fields; a new env that leaves one out does
//! not compile.

use crate::scene::SceneSpec;

use super::goals::{Anchors, CommandRanges, Goal};
use super::metrics::Metric;
use super::rewards::{self as r, RewardTerm};
use super::rng::Rng;

pub struct EnvSpec {
    pub name: &'static str,
    /// Named reward terms with their scales (per second; the env multiplies by the policy dt).
    pub rewards: &'static [RewardTerm],
    /// Contact above 1 N on a body whose name contains one of these ends the episode.
    pub terminate_on: &'static [&'static str],
    /// Bodies counted by the `collision` term.
    pub penalize_on: &'static [&'static str],
    /// Width of the goal block the actor observes (and of `VecEnv::goals`).
    pub goal_dim: usize,
    /// Each goal lasts U[lo, hi] s (a new one is also drawn at every reset).
    pub goal_period_s: (f32, f32),
    /// Training episode length, s (evaluation sets its own, `sb_blend::eval`).
    pub episode_s: f32,
    /// Gait-phase reward shaping and its critic inputs (walking).
    pub gait: bool,
    /// Width of the actor's `clock` block (sin, cos of the gait phase) between goal and
    /// proprioception: walking's, and every task's (a blended walking skill sees its clock).
    pub clock_dim: usize,
    pub scene: SceneSource,
    pub sample_goal: GoalSampler,
    /// The evaluation protocol's episode (`sb-eval`, docs/reference.md §5.1).
    pub eval: EvalProtocol,
}

/// The env's scene: built by code (compiled specs), or declared as data (`declared.rs`).
pub enum SceneSource {
    Code(fn() -> SceneSpec),
    Declared(SceneSpec),
}

/// How each goal is drawn: by code, or from a declared box (world frame, m).
pub enum GoalSampler {
    Code(fn(&mut Rng, &Anchors, &CommandRanges) -> Goal),
    /// One wrist (0 = left, 1 = right) to a point drawn uniformly in [lo, hi].
    HandInBox {
        hand: usize,
        lo: [f32; 3],
        hi: [f32; 3],
    },
    /// The scene's movable object starts at a point drawn in [lo, hi]; its target is that point
    /// plus an offset drawn in [offset_lo, offset_hi].
    ObjectInBox {
        lo: [f32; 3],
        hi: [f32; 3],
        offset_lo: [f32; 3],
        offset_hi: [f32; 3],
    },
    /// Both wrists, each to a point drawn uniformly in its box (left, right).
    WristsInBoxes {
        lo: [[f32; 3]; 2],
        hi: [[f32; 3]; 2],
    },
}

impl GoalSampler {
    pub fn sample(&self, rng: &mut Rng, anchors: &Anchors, commands: &CommandRanges) -> Goal {
        let mut point = |lo: &[f32; 3], hi: &[f32; 3]| {
            crate::Vector::new(rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), rng.uniform(lo[2], hi[2]))
        };
        match self {
            GoalSampler::Code(f) => f(rng, anchors, commands),
            GoalSampler::HandInBox { hand, lo, hi } => Goal::Wrist { hand: *hand, target: point(lo, hi) },
            GoalSampler::ObjectInBox { lo, hi, offset_lo, offset_hi } => {
                let spawn = point(lo, hi);
                Goal::Box { spawn, target: spawn + point(offset_lo, offset_hi) }
            }
            GoalSampler::WristsInBoxes { lo, hi } => {
                let left = point(&lo[0], &hi[0]);
                Goal::Wrists { target: [left, point(&lo[1], &hi[1])] }
            }
        }
    }
}

/// How `sb-eval` runs the env (no noise or pushes: `EnvConfig::evaluation`).
pub struct EvalProtocol {
    pub episode_s: f32,
    /// Goal period replacing `goal_period_s`, if the protocol sets its own.
    pub goal_period_s: Option<(f32, f32)>,
    /// The accuracy reported, and when it is read.
    pub metric: Metric,
}

/// A primitive skill: its env, and what a caller or a blender needs to drive it.
pub struct SkillSpec {
    pub env: EnvSpec,
    /// The goal from its raw form (the units of `VecEnv::goals`), for caller-held goals.
    pub goal_from_raw: fn(&[f32]) -> Goal,
    /// Range a blender's subgoal for this skill is clamped to, in goal-block units (official
    /// `low_high`).
    pub subgoal_clamp: (f32, f32),
    /// A task's table and object the skill can train in front of (`reach_scene_prob`), if any.
    pub practice_scene: Option<&'static PracticeScene>,
}

/// A task's table and object, for a skill to train in front of (reaching in BoxPush's, with
/// `reach_scene_prob`): the env places both per episode as the task has them, or parks them.
pub struct PracticeScene {
    /// The table and the object, without the task's goal marker.
    pub scene: fn() -> SceneSpec,
    pub table: &'static str,
    pub object: &'static str,
    /// Where the task has them, robot at the origin facing +x.
    pub table_centre: crate::Vector,
    pub object_spawn: fn(&mut Rng) -> crate::Vector,
    /// The task's `terminate_on`: the skill's other terminating links (the forearms) may touch
    /// the table and the object only, as the task allows.
    pub task_terminate_on: &'static [&'static str],
}

/// A high-level task: its env, and the skills its blender composes, in blend order.
pub struct TaskSpec {
    /// One line on what the task asks.
    pub describe: &'static str,
    pub env: EnvSpec,
    pub skills: &'static [&'static str],
    /// Task-goal values that are already a skill's subgoal (or its first values): (skill, start,
    /// end) of the task's goal block. A blender may start out passing them through
    /// (`sb-train task`'s jump start, python/skillblender/hierarchical.py `init_goal_passthrough`).
    pub goal_passthrough: Option<(&'static str, usize, usize)>,
    /// The mirror rule (by name, `sb_blend::mirror::MirrorRule`) whose episodes the task's script
    /// and its blenders run as their mirror image, if any.
    pub mirror: Option<&'static str>,
    /// The skill whose subgoal a gated blender switches between the script's modes (`distill
    /// --gate`), for a task whose script reports modes.
    pub gated_skill: Option<&'static str>,
}

pub(crate) const fn term(name: &'static str, scale: f32, f: r::RewardFn) -> RewardTerm {
    RewardTerm { name, scale, f }
}

/// The regularisation terms every skill carries (official scales).
pub(crate) const REGULARISATION: [RewardTerm; 3] =
    [term("torques", -1e-5, r::torques), term("dof_vel", -5e-4, r::dof_vel), term("dof_acc", -1e-7, r::dof_acc)];
