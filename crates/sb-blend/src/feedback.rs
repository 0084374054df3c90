//! A blender that sees its own previous output (`blend.feedback` in `policy.json`): its network
//! reads [task observation | feedback], the feedback being the previous step's clamped subgoals
//! and per-joint weights of the same rollout, zero at an episode's first step.
//!
//! Why: a network without memory must read a script's phase from the observation alone. BoxPush's
//! script side-steps, stands, then pushes, and its push latches once the hand is behind the cube;
//! a memoryless network averages over the phases (docs/scripted-blenders.md, "Imitating the BoxPush script"). Its own
//! last weights and subgoals tell it which phase it was in.
//!
//! Each rollout is a row of the batch, the same rollout in the same row at every call. An episode's
//! first step is told by the gait clock ([`first_step`]), as the mirror does; the feedback is in
//! the frame the network runs in (mirrored, for a mirrored episode).

use std::sync::Mutex;

use sb_sim::envs::Task;

use crate::blend::Blender;
use crate::mirror::{clock_column, first_step};

pub struct Feedback {
    clock_at: usize,
    subgoal_dim: usize,
    weight_dim: usize,
    /// Per rollout: the feedback its next step reads.
    prev: Mutex<Vec<f32>>,
}

impl Feedback {
    /// The feedback of `blender`'s outputs in `task`'s episodes; an error if the task observes no
    /// gait clock (its episodes' first steps cannot be told).
    pub fn new(task: Task, blender: &Blender) -> Result<Self, String> {
        Self::with_dims(task, blender.subgoal_dim(), blender.skills.len() * blender.num_joints)
    }

    fn with_dims(task: Task, subgoal_dim: usize, weight_dim: usize) -> Result<Self, String> {
        let clock_at = clock_column(task, "a blender with feedback")?;
        Ok(Self { clock_at, subgoal_dim, weight_dim, prev: Mutex::new(vec![]) })
    }

    /// Width of the feedback block: [subgoals | weights, skill-major].
    pub fn dim(&self) -> usize {
        self.subgoal_dim + self.weight_dim
    }

    /// Writes each row's feedback block at column `at` of `input` (rows `width` wide). `obs` (as
    /// the env gave it) tells the episodes' first steps, whose feedback is zero.
    pub fn fill(&self, obs: &[f32], batch: usize, input: &mut [f32], width: usize, at: usize) {
        let (d, f) = (obs.len() / batch, self.dim());
        assert_eq!(input.len(), batch * width, "feedback buffer size");
        assert!(at + f <= width, "feedback block outside the row");
        let mut prev = self.prev.lock().unwrap_or_else(|e| e.into_inner());
        prev.resize(batch * f, 0.0);
        for r in 0..batch {
            if first_step(&obs[r * d..(r + 1) * d], self.clock_at) {
                prev[r * f..(r + 1) * f].fill(0.0);
            }
            input[r * width + at..r * width + at + f].copy_from_slice(&prev[r * f..(r + 1) * f]);
        }
    }

    /// Keeps this step's clamped subgoals [batch × Σ goal] and weights [batch × K × J] (in the
    /// network's frame) for the next.
    pub fn remember(&self, weights: &[f32], subgoals: &[f32], batch: usize) {
        let (f, ng, nw) = (self.dim(), self.subgoal_dim, self.weight_dim);
        let mut prev = self.prev.lock().unwrap_or_else(|e| e.into_inner());
        prev.resize(batch * f, 0.0);
        for r in 0..batch {
            prev[r * f..r * f + ng].copy_from_slice(&subgoals[r * ng..(r + 1) * ng]);
            prev[r * f + ng..(r + 1) * f].copy_from_slice(&weights[r * nw..(r + 1) * nw]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sb_sim::envs::{obs_layout, EnvKind};

    #[test]
    fn the_network_reads_the_last_output_of_its_row_and_zero_at_an_episode_start() {
        let f = Feedback::with_dims(Task::BoxPush, 2, 3).unwrap();
        let d = obs_layout(EnvKind::Task(Task::BoxPush)).last().unwrap().1.end;
        let clock = f.clock_at;
        let mut obs = vec![0.5; 2 * d];
        let mut input = vec![f32::NAN; 2 * (d + 5)];
        f.fill(&obs, 2, &mut input, d + 5, d);
        assert!(input[d..d + 5].iter().all(|&v| v == 0.0), "nothing before the first output");
        f.remember(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], &[1.0, 2.0, 3.0, 4.0], 2);
        // Row 1 starts a new episode (its gait clock reads (0, 1)); row 0 goes on.
        obs[d + clock..d + clock + 2].copy_from_slice(&[0.0, 1.0]);
        f.fill(&obs, 2, &mut input, d + 5, d);
        assert_eq!(&input[d..d + 5], &[1.0, 2.0, 0.1, 0.2, 0.3], "subgoals, then weights");
        assert!(input[2 * d + 5..].iter().all(|&v| v == 0.0), "a new episode starts from nothing");
        assert!(input[..d].iter().all(|v| v.is_nan()), "columns outside the block untouched");
    }
}
