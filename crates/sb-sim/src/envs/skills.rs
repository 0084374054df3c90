//! The four primitive skills, one spec per file (`skills/<skill>.rs`): goal, terminations and
//! reward terms with their scales. Scales are those of the official configs (docs/reference.md §2);
//! the env multiplies them by the policy dt.

mod reaching;
mod squatting;
mod stepping;
mod walking;

use super::goals::Goal;
use super::spec::SkillSpec;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skill {
    Walking,
    Reaching,
    Squatting,
    Stepping,
}

impl Skill {
    pub const ALL: [Skill; 4] = [Skill::Walking, Skill::Reaching, Skill::Squatting, Skill::Stepping];

    /// The skill's spec: the one place its facts live.
    pub fn spec(self) -> &'static SkillSpec {
        match self {
            Skill::Walking => &walking::SPEC,
            Skill::Reaching => &reaching::SPEC,
            Skill::Squatting => &squatting::SPEC,
            Skill::Stepping => &stepping::SPEC,
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().env.name
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    pub fn goal_dim(self) -> usize {
        self.spec().env.goal_dim
    }

    /// The goal from its raw form (the units of `VecEnv::goals`): walking (vx, vy, ωz), reaching
    /// both wrist targets, squatting the pelvis height, stepping both foot xy targets.
    pub fn goal_from_raw(self, g: &[f32]) -> Goal {
        (self.spec().goal_from_raw)(g)
    }

    /// Range a blender's subgoal for this skill is clamped to, in the units of its goal block
    /// (official `low_high`).
    pub fn subgoal_clamp(self) -> (f32, f32) {
        self.spec().subgoal_clamp
    }
}
