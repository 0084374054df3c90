//! A blender that decides every k control steps (`blend.hold` in policy.json): its output is
//! computed at each episode's first step and every k steps after, and held in between, as
//! `sb-train task` trains it (python/skillblender/rsl.py `BlendingEnv`, a semi-MDP). The skills
//! underneath still act every step on fresh observations.

use std::sync::Mutex;

use sb_sim::envs::Task;

use crate::mirror::{clock_column, first_step};

pub struct Hold {
    pub steps: usize,
    clock_at: usize,
    /// Per rollout row: steps since its last decision, and that decision's output.
    state: Mutex<(Vec<usize>, Vec<f32>)>,
}

impl Hold {
    /// An error if `steps` is 0 or the task observes no gait clock (its episodes' first steps).
    pub fn new(task: Task, steps: usize) -> Result<Self, String> {
        if steps == 0 {
            return Err("blend.hold must be at least 1 control step".into());
        }
        let clock_at = clock_column(task, "a blender that holds its output")?;
        Ok(Self { steps, clock_at, state: Mutex::new((vec![], vec![])) })
    }

    /// Replaces the rows of `out` (batch × width, the network's fresh output for `obs`) that are
    /// not due a decision by their held output, and holds the fresh ones. Rows are rollouts, the
    /// same rollout in the same row at every call; a new batch size starts every row afresh.
    pub fn apply(&self, obs: &[f32], batch: usize, out: &mut [f32]) {
        let (d, width) = (obs.len() / batch, out.len() / batch);
        let mut guard = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let (since, held) = &mut *guard;
        if since.len() != batch || held.len() != out.len() {
            *since = vec![0; batch];
            *held = out.to_vec();
        }
        for r in 0..batch {
            let row = r * width..(r + 1) * width;
            if since[r] == 0 || first_step(&obs[r * d..(r + 1) * d], self.clock_at) {
                held[row.clone()].copy_from_slice(&out[row]);
                since[r] = 0;
            } else {
                out[row.clone()].copy_from_slice(&held[row]);
            }
            since[r] = (since[r] + 1) % self.steps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sb_sim::envs::obs_layout;
    use sb_sim::envs::EnvKind;

    #[test]
    fn output_is_held_for_k_steps_and_renewed_at_an_episode_start() {
        let task = Task::FarReach;
        let d = obs_layout(EnvKind::Task(task)).last().unwrap().1.end;
        let clock = clock_column(task, "test").unwrap();
        let hold = Hold::new(task, 3).unwrap();
        let mut obs = vec![0.5; d];
        let fresh = |t: f32| vec![t, -t];
        let mut seen = vec![];
        for t in 0..7 {
            if t == 4 {
                // a new episode: the clock reads (0, 1)
                obs[clock] = 0.0;
                obs[clock + 1] = 1.0;
            } else {
                obs[clock] = 0.5;
                obs[clock + 1] = 0.5;
            }
            let mut out = fresh(t as f32);
            hold.apply(&obs, 1, &mut out);
            seen.push(out[0]);
        }
        assert_eq!(seen, vec![0.0, 0.0, 0.0, 3.0, 4.0, 4.0, 4.0]);
        assert!(Hold::new(task, 0).is_err());
    }
}
