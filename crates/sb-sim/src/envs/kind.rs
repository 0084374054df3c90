//! Every env `make` knows: a primitive skill or a high-level task, behind one interface that reads
//! the env's spec (`spec.rs`).

use crate::scene::SceneSpec;

use super::goals::{Anchors, CommandRanges, Goal};
use super::rewards::RewardTerm;
use super::rng::Rng;
use super::skills::Skill;
use super::spec::{EnvSpec, PracticeScene, SceneSource};
use super::tasks::Task;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EnvKind {
    Skill(Skill),
    Task(Task),
}

impl EnvKind {
    pub fn all() -> Vec<EnvKind> {
        Skill::all().into_iter().map(EnvKind::Skill).chain(Task::all().into_iter().map(EnvKind::Task)).collect()
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().into_iter().find(|k| k.name() == name)
    }

    /// The env's spec (the part skills and tasks share).
    pub fn spec(self) -> &'static EnvSpec {
        match self {
            EnvKind::Skill(s) => &s.spec().env,
            EnvKind::Task(t) => &t.spec().env,
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().name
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
        self.spec().rewards
    }

    /// A skill's task scene to train in front of (`reach_scene_prob`), if it has one.
    pub fn practice_scene(self) -> Option<&'static PracticeScene> {
        match self {
            EnvKind::Skill(s) => s.spec().practice_scene,
            EnvKind::Task(_) => None,
        }
    }

    pub fn terminate_on(self) -> &'static [&'static str] {
        self.spec().terminate_on
    }

    pub fn penalize_on(self) -> &'static [&'static str] {
        self.spec().penalize_on
    }

    pub fn goal_period_s(self) -> (f32, f32) {
        self.spec().goal_period_s
    }

    pub fn goal_dim(self) -> usize {
        self.spec().goal_dim
    }

    pub fn clock_dim(self) -> usize {
        self.spec().clock_dim
    }

    pub fn has_gait(self) -> bool {
        self.spec().gait
    }

    pub fn scene(self) -> SceneSpec {
        match &self.spec().scene {
            SceneSource::Code(f) => f(),
            SceneSource::Declared(scene) => scene.clone(),
        }
    }

    pub fn episode_s(self) -> f32 {
        self.spec().episode_s
    }

    pub fn sample_goal(self, rng: &mut Rng, anchors: &Anchors, commands: &CommandRanges) -> Goal {
        self.spec().sample_goal.sample(rng, anchors, commands)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_env_is_registered_once_under_its_own_name() {
        let all = EnvKind::all();
        for k in &all {
            assert_eq!(EnvKind::from_name(k.name()), Some(*k));
            assert!(k.goal_dim() > 0 && k.episode_s() > 0.0 && !k.rewards().is_empty(), "{}", k.name());
        }
        let mut names: Vec<_> = all.iter().map(|k| k.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len(), "two envs share a name");
    }

    #[test]
    fn tasks_compose_known_skills_and_see_the_gait_clock() {
        for t in Task::all() {
            assert!(!t.skills().is_empty());
            for s in t.skills() {
                assert!(Skill::from_name(s).is_some(), "{} composes unknown skill {s}", t.name());
            }
            // A blended walking skill observes the clock it was trained with.
            assert_eq!(EnvKind::Task(t).clock_dim(), EnvKind::Skill(Skill::Walking).clock_dim());
        }
    }
}
