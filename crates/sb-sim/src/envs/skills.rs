//! The four primitive skills, one spec per file (`skills/<skill>.rs`): goal, terminations and
//! reward terms with their scales. Scales are those of the official configs (docs/reference.md §2);
//! the env multiplies them by the policy dt. Skills declared as data (`declared.rs`) join them.

mod reaching;
mod squatting;
mod stepping;
mod walking;

use super::declared;
use super::goals::Goal;
use super::spec::SkillSpec;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Skill {
    Walking,
    Reaching,
    Squatting,
    Stepping,
    /// A skill declared as data (`declared::declare`), by its place in the registry.
    Declared(u16),
}

impl Skill {
    /// The compiled skills.
    pub const ALL: [Skill; 4] = [Skill::Walking, Skill::Reaching, Skill::Squatting, Skill::Stepping];

    /// The compiled skills, then every declared one (in the order they were declared).
    pub fn all() -> Vec<Skill> {
        Self::ALL.into_iter().chain(declared::skills()).collect()
    }

    /// The skill's spec: the one place its facts live.
    pub fn spec(self) -> &'static SkillSpec {
        match self {
            Skill::Walking => &walking::SPEC,
            Skill::Reaching => &reaching::SPEC,
            Skill::Squatting => &squatting::SPEC,
            Skill::Stepping => &stepping::SPEC,
            Skill::Declared(i) => declared::skill_spec(i),
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().env.name
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|s| s.name() == name)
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
