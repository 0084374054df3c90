//! High-level tasks of SkillBench (reference spec §3), one spec per file (`tasks/<task>.rs`). A
//! task env is the skill env machinery with a scene and a task goal; the blender (Python, and
//! `sb-blend` in Rust) drives frozen skills in it.

mod box_push;
mod far_reach;

use super::spec::TaskSpec;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Task {
    /// Both wrists to targets up to ~2.25 m away: walk, then reach.
    FarReach,
    /// Push a 1 kg cube across a table to a goal.
    BoxPush,
}

impl Task {
    pub const ALL: [Task; 2] = [Task::FarReach, Task::BoxPush];

    /// The task's spec: the one place its facts live.
    pub fn spec(self) -> &'static TaskSpec {
        match self {
            Task::FarReach => &far_reach::SPEC,
            Task::BoxPush => &box_push::SPEC,
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().env.name
    }

    /// Skills the blender composes, in blend order (spec §3 table).
    pub fn skills(self) -> &'static [&'static str] {
        self.spec().skills
    }
}
