//! Every env `make` knows: a primitive skill or a high-level task, behind one interface.

use crate::scene::SceneSpec;

use super::goals::{Anchors, CommandRanges, Goal};
use super::rewards::RewardTerm;
use super::rng::Rng;
use super::skills::Skill;
use super::tasks::Task;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnvKind {
    Skill(Skill),
    Task(Task),
}

impl EnvKind {
    pub fn all() -> Vec<EnvKind> {
        Skill::ALL.into_iter().map(EnvKind::Skill).chain(Task::ALL.into_iter().map(EnvKind::Task)).collect()
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|k| k.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            EnvKind::Skill(s) => s.name(),
            EnvKind::Task(t) => t.name(),
        }
    }

    pub fn skill(self) -> Option<Skill> {
        match self {
            EnvKind::Skill(s) => Some(s),
            EnvKind::Task(_) => None,
        }
    }

    pub fn task(self) -> Option<Task> {
        match self {
            EnvKind::Task(t) => Some(t),
            EnvKind::Skill(_) => None,
        }
    }

    pub fn rewards(self) -> &'static [RewardTerm] {
        match self {
            EnvKind::Skill(s) => s.rewards(),
            EnvKind::Task(t) => t.rewards(),
        }
    }

    pub fn terminate_on(self) -> &'static [&'static str] {
        match self {
            EnvKind::Skill(s) => s.terminate_on(),
            EnvKind::Task(t) => t.terminate_on(),
        }
    }

    pub fn penalize_on(self) -> &'static [&'static str] {
        match self {
            EnvKind::Skill(s) => s.penalize_on(),
            EnvKind::Task(_) => &[],
        }
    }

    pub fn goal_period_s(self) -> (f32, f32) {
        match self {
            EnvKind::Skill(s) => s.goal_period_s(),
            EnvKind::Task(t) => t.goal_period_s(),
        }
    }

    pub fn goal_dim(self) -> usize {
        match self {
            EnvKind::Skill(s) => s.goal_dim(),
            EnvKind::Task(t) => t.goal_dim(),
        }
    }

    /// Width of the `clock` block between goal and proprioception: walking's, and every task's
    /// (so a blended walking skill sees the clock it was trained with).
    pub fn clock_dim(self) -> usize {
        match self {
            EnvKind::Skill(s) => s.clock_dim(),
            EnvKind::Task(_) => 2,
        }
    }

    /// Gait-phase reward shaping and its critic inputs (walking only).
    pub fn has_gait(self) -> bool {
        self == EnvKind::Skill(Skill::Walking)
    }

    pub fn scene(self) -> SceneSpec {
        match self {
            EnvKind::Skill(_) => SceneSpec::empty(),
            EnvKind::Task(t) => t.scene(),
        }
    }

    /// Training episode length, s.
    pub fn episode_s(self) -> f32 {
        match self {
            EnvKind::Skill(_) => 24.0,
            EnvKind::Task(t) => t.episode_s(),
        }
    }

    pub fn sample_goal(self, rng: &mut Rng, anchors: &Anchors, commands: &CommandRanges) -> Goal {
        match self {
            EnvKind::Skill(s) => s.sample_goal(rng, anchors, commands),
            EnvKind::Task(t) => t.sample_goal(rng, anchors),
        }
    }
}
