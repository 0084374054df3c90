//! High-level tasks of SkillBench (docs/reference.md §3), one spec per file (`tasks/<task>.rs`), and
//! the tasks declared as data at run time (`declared.rs`). A task env is the skill env machinery with
//! a scene and a task goal; the blender (Python, and `sb-blend` in Rust) drives frozen skills in it.

pub(crate) mod box_push;
pub use box_push::TABLE_NEAR_EDGE_X;
mod button_press;
mod far_reach;

use super::declared;
use super::spec::TaskSpec;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Task {
    /// Both wrists to targets up to ~2.25 m away: walk, then reach.
    FarReach,
    /// Push a 1 kg cube across a table to a goal.
    BoxPush,
    /// Press a point on a wall with the left hand.
    ButtonPress,
    /// A task declared as data (`declared::declare`), by its place in the registry.
    Declared(u16),
}

impl Task {
    /// The compiled tasks.
    pub const ALL: [Task; 3] = [Task::FarReach, Task::BoxPush, Task::ButtonPress];

    /// The compiled tasks, then every declared one (in the order they were declared).
    pub fn all() -> Vec<Task> {
        Self::ALL.into_iter().chain(declared::tasks()).collect()
    }

    /// The task's spec: the one place its facts live.
    pub fn spec(self) -> &'static TaskSpec {
        match self {
            Task::FarReach => &far_reach::SPEC,
            Task::BoxPush => &box_push::SPEC,
            Task::ButtonPress => &button_press::SPEC,
            Task::Declared(i) => declared::spec(i),
        }
    }

    pub fn name(self) -> &'static str {
        self.spec().env.name
    }

    /// Skills the blender composes, in blend order (docs/reference.md §3 table).
    pub fn skills(self) -> &'static [&'static str] {
        self.spec().skills
    }

    /// [`TaskSpec::goal_passthrough`].
    pub fn goal_passthrough(self) -> Option<(&'static str, usize, usize)> {
        self.spec().goal_passthrough
    }
}
