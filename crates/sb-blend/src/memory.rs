//! A blender that remembers its episode (`blend.memory` in `policy.json`): its network reads,
//! after the task observation, the task goal block as it was at the episode's
//! first step and the time into the episode, min(t, horizon) / horizon.
//!
//! Why: BoxPush's script aims its push once, at the episode's first step (a cube that starts
//! near the table's edge is pushed to a goal shifted forward), and runs its phases on a clock
//! (side-step, stand, push). A network that sees only the present cannot tell the aim once the
//! cube has moved, nor the phase; the script's push mode was found in 83 % of states without
//! the memory and 86 % with it (docs/scripted-blenders.md, "Imitating the BoxPush script").
//!
//! Each rollout is a row of the batch, the same rollout in the same row at every call. An
//! episode's first step is told by the gait clock (`crate::mirror::first_step`), as the mirror and
//! the hold do; the goal block remembered is the one the network sees (mirrored, for a
//! mirrored episode). `python/skillblender/memory.py` is the training side, pinned to this by
//! tests/test_memory.py.

use std::sync::Mutex;

use sb_sim::envs::Task;

use crate::mirror::{clock_column, first_step};

pub struct Memory {
    clock_at: usize,
    goal_dim: usize,
    horizon_steps: f32,
    /// Per rollout: [goal block at its episode's first step | steps since then]; empty before
    /// the first call.
    state: Mutex<Vec<f32>>,
}

impl Memory {
    /// The memory of `task`'s episodes: its first `goal_dim` observations at the first step, and
    /// the time in steps of `policy_dt` against `horizon_s`. An error if the task observes no
    /// gait clock or the horizon is not a positive time.
    pub fn new(task: Task, goal_dim: usize, horizon_s: f32, policy_dt: f32) -> Result<Self, String> {
        let clock_at = clock_column(task, "a blender with memory")?;
        if !(horizon_s.is_finite() && horizon_s > 0.0 && policy_dt > 0.0) {
            return Err(format!("memory horizon_s must be a positive time, got {horizon_s}"));
        }
        Ok(Self { clock_at, goal_dim, horizon_steps: horizon_s / policy_dt, state: Mutex::new(vec![]) })
    }

    /// Width of the memory block: [goal block | time].
    pub fn dim(&self) -> usize {
        self.goal_dim + 1
    }

    /// Writes each row's memory block at column `at` of `input` (rows `width` wide). `obs` (as
    /// the env gave it) tells the episodes' first steps, `seen` (the rows the network sees) gives
    /// the goal block remembered there.
    pub fn fill(&self, obs: &[f32], seen: &[f32], batch: usize, input: &mut [f32], width: usize, at: usize) {
        let (d, m, g) = (obs.len() / batch, self.dim(), self.goal_dim);
        assert_eq!((seen.len(), input.len()), (batch * d, batch * width), "memory buffer size");
        assert!(at + m <= width && g <= d, "memory block outside the row");
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let fresh = state.len() != batch * m;
        if fresh {
            state.clear();
            state.resize(batch * m, 0.0);
        }
        for r in 0..batch {
            let s = &mut state[r * m..(r + 1) * m];
            if fresh || first_step(&obs[r * d..(r + 1) * d], self.clock_at) {
                s[..g].copy_from_slice(&seen[r * d..r * d + g]);
                s[g] = 0.0;
            } else {
                s[g] += 1.0;
            }
            let row = &mut input[r * width + at..r * width + at + m];
            row[..g].copy_from_slice(&s[..g]);
            row[g] = s[g].min(self.horizon_steps) / self.horizon_steps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sb_sim::envs::{obs_layout, EnvKind};

    #[test]
    fn each_row_keeps_its_episodes_first_goal_and_counts_time_up_to_the_horizon() {
        let m = Memory::new(Task::BoxPush, 2, 0.1, 0.02).unwrap(); // a 5-step horizon
        let d = obs_layout(EnvKind::Task(Task::BoxPush)).last().unwrap().1.end;
        let mut obs = vec![0.5; 2 * d];
        let (width, at) = (d + 4, d + 1);
        let mut input = vec![f32::NAN; 2 * width];
        let seen: Vec<f32> = obs.iter().map(|v| -v).collect();
        m.fill(&obs, &seen, 2, &mut input, width, at);
        assert_eq!(&input[at..at + 3], &[-0.5, -0.5, 0.0], "the seen goal block, time 0");
        obs[0] = 9.0; // the goal moves on: what is remembered stays
        for _ in 0..7 {
            m.fill(&obs, &seen, 2, &mut input, width, at);
        }
        assert_eq!(&input[at..at + 3], &[-0.5, -0.5, 1.0], "time capped at the horizon");
        // Row 1 starts a new episode (its gait clock reads (0, 1)); row 0 goes on.
        let clock = m.clock_at;
        obs[d + clock..d + clock + 2].copy_from_slice(&[0.0, 1.0]);
        obs[d] = 3.0;
        let seen: Vec<f32> = obs.clone();
        m.fill(&obs, &seen, 2, &mut input, width, at);
        assert_eq!(&input[width + at..width + at + 3], &[3.0, 0.5, 0.0], "a new episode remembers its own start");
        assert_eq!(&input[at..at + 3], &[-0.5, -0.5, 1.0]);
        assert!(input[d].is_nan(), "columns outside the block untouched");
        assert!(Memory::new(Task::BoxPush, 2, 0.0, 0.02).is_err());
    }
}
