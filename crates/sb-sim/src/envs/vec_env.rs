//! A batch of envs stepped in parallel, writing into caller-owned buffers (the Python binding
//! hands in numpy memory, so nothing is copied).

use rayon::prelude::*;

use crate::error::{Result, SimError};
use crate::robot::h1::NUM_JOINTS;
use crate::robot::RobotModel;
use crate::workers::Workers;

use super::config::EnvConfig;
use super::env::{obs_layout, Env, StepResult};
use super::kind::EnvKind;

/// Caller-owned output buffers, row-major per env.
pub struct Buffers<'a> {
    pub obs: &'a mut [f32],
    pub privileged: &'a mut [f32],
    pub rewards: &'a mut [f32],
    pub dones: &'a mut [f32],
    pub time_outs: &'a mut [f32],
    /// num_envs × num_terms, dt-scaled reward term values of the last step.
    pub terms: &'a mut [f32],
}

/// Output buffers owned by the caller's side, sized for one `VecEnv` (Rust callers: the
/// evaluator, benchmarks); `view` lends them to `reset`/`step`.
pub struct OwnedBuffers {
    pub obs: Vec<f32>,
    pub privileged: Vec<f32>,
    pub rewards: Vec<f32>,
    pub dones: Vec<f32>,
    pub time_outs: Vec<f32>,
    pub terms: Vec<f32>,
}

impl OwnedBuffers {
    pub fn for_env(env: &VecEnv) -> Self {
        let n = env.num_envs();
        Self {
            obs: vec![0.0; n * env.num_obs()],
            privileged: vec![0.0; n * env.num_privileged_obs()],
            rewards: vec![0.0; n],
            dones: vec![0.0; n],
            time_outs: vec![0.0; n],
            terms: vec![0.0; n * env.reward_names().len()],
        }
    }

    pub fn view(&mut self) -> Buffers<'_> {
        Buffers {
            obs: &mut self.obs,
            privileged: &mut self.privileged,
            rewards: &mut self.rewards,
            dones: &mut self.dones,
            time_outs: &mut self.time_outs,
            terms: &mut self.terms,
        }
    }
}

/// One env's slots in a step: (((((env, action), obs), privileged obs), (reward terms, final obs)),
/// (reward, (done, time-out))).
type Row<'a> = (
    (
        ((((&'a mut Env, &'a [f32]), &'a mut [f32]), &'a mut [f32]), (&'a mut [f32], &'a mut [f32])),
        (&'a mut f32, (&'a mut f32, &'a mut f32)),
    ),
    &'a bool,
);

pub struct VecEnv {
    kind: EnvKind,
    envs: Vec<Env>,
    workers: Workers,
    /// Per env, the actor observation that ended its last episode (see [`VecEnv::final_obs`]).
    final_obs: Vec<f32>,
    /// `false` per env: what [`VecEnv::step`] passes as `paused`.
    no_pause: Vec<bool>,
}

impl VecEnv {
    pub fn new(
        model: &RobotModel,
        kind: EnvKind,
        cfg: &EnvConfig,
        num_envs: usize,
        seed: u64,
        threads: Option<usize>,
    ) -> Result<Self> {
        if num_envs == 0 {
            return Err(SimError::Config("num_envs must be ≥ 1".into()));
        }
        // Before anything is allocated: 10⁷ envs must be an error, not an abort.
        let what = format!("{num_envs} {} envs", kind.name());
        crate::resources::check_memory(&what, num_envs, crate::resources::ENV_BYTES)?;
        let workers = Workers::new(threads, num_envs)?;
        let envs = workers.build(num_envs, |i| Env::new(model, kind, cfg, seed, i as u64))?;
        let final_obs = vec![0.0; num_envs * envs[0].num_obs()];
        let no_pause = vec![false; envs.len()];
        Ok(Self { kind, envs, workers, final_obs, no_pause })
    }

    pub fn kind(&self) -> EnvKind {
        self.kind
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }
    pub fn num_obs(&self) -> usize {
        self.envs[0].num_obs()
    }
    pub fn num_privileged_obs(&self) -> usize {
        self.envs[0].num_privileged_obs()
    }
    pub fn num_actions(&self) -> usize {
        NUM_JOINTS
    }
    pub fn max_episode_steps(&self) -> u32 {
        self.envs[0].max_episode_steps()
    }
    pub fn reward_names(&self) -> Vec<&'static str> {
        self.kind.rewards().iter().map(|t| t.name).collect()
    }
    pub fn obs_layout(&self) -> Vec<(&'static str, std::ops::Range<usize>)> {
        obs_layout(self.kind)
    }
    /// How the goal block is encoded (the same for every env of a batch).
    pub fn goal_encoding(&self) -> super::goals::GoalEncoding {
        self.envs[0].goal().encoding()
    }
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }
    pub fn env_mut(&mut self, i: usize) -> Result<&mut Env> {
        let n = self.envs.len();
        self.envs.get_mut(i).ok_or(SimError::EnvIndex { index: i, num_envs: n })
    }

    fn check(&self, b: &Buffers) -> Result<()> {
        let n = self.num_envs();
        let sizes = [
            ("obs buffer", b.obs.len(), n * self.num_obs()),
            ("privileged buffer", b.privileged.len(), n * self.num_privileged_obs()),
            ("rewards buffer", b.rewards.len(), n),
            ("dones buffer", b.dones.len(), n),
            ("time_outs buffer", b.time_outs.len(), n),
            ("terms buffer", b.terms.len(), n * self.kind.rewards().len()),
        ];
        for (what, got, expected) in sizes {
            if got != expected {
                return Err(SimError::Length { what, expected, got });
            }
        }
        Ok(())
    }

    /// Resets every env and writes the first observations.
    pub fn reset(&mut self, b: &mut Buffers) -> Result<()> {
        self.check(b)?;
        self.workers.for_each(&mut self.envs, |_, e| e.reset());
        b.rewards.fill(0.0);
        b.dones.fill(0.0);
        b.time_outs.fill(0.0);
        b.terms.fill(0.0);
        self.observe(b)
    }

    /// Writes the current observations without stepping.
    pub fn observe(&mut self, b: &mut Buffers) -> Result<()> {
        self.check(b)?;
        let (no, np) = (self.num_obs(), self.num_privileged_obs());
        // The same rows, zipped in parallel or on this thread (see `Workers`).
        let write = |((e, o), p): ((&mut Env, &mut [f32]), &mut [f32])| e.write_observations(o, p);
        match self.workers.pool() {
            Some(pool) => pool.install(|| {
                self.envs
                    .par_iter_mut()
                    .zip(b.obs.par_chunks_mut(no))
                    .zip(b.privileged.par_chunks_mut(np))
                    .for_each(write)
            }),
            None => self.envs.iter_mut().zip(b.obs.chunks_mut(no)).zip(b.privileged.chunks_mut(np)).for_each(write),
        }
        Ok(())
    }

    /// One policy step of every env. Actions are checked first: NaN/inf names the env and
    /// nothing is stepped.
    pub fn step(&mut self, actions: &[f32], b: &mut Buffers) -> Result<()> {
        // All false, kept between calls: no allocation per step.
        let none = std::mem::take(&mut self.no_pause);
        let r = self.step_except(actions, b, &none);
        self.no_pause = none;
        r
    }

    /// [`VecEnv::step`] with the envs where `paused` is true left as they are: their observations
    /// stay, their reward, done and time-out are 0 (gymnasium's next-step autoreset: a finished
    /// env shows its next episode's first observation for one step before it moves).
    pub fn step_except(&mut self, actions: &[f32], b: &mut Buffers, paused: &[bool]) -> Result<()> {
        self.check(b)?;
        if paused.len() != self.num_envs() {
            return Err(SimError::Length { what: "paused", expected: self.num_envs(), got: paused.len() });
        }
        let expected = self.num_envs() * NUM_JOINTS;
        if actions.len() != expected {
            return Err(SimError::Length { what: "actions", expected, got: actions.len() });
        }
        if let Some(i) = actions.iter().position(|a| !a.is_finite()) {
            let joint = i % NUM_JOINTS;
            return Err(SimError::NonFiniteAction {
                env: i / NUM_JOINTS,
                joint,
                joint_name: crate::h1::JOINT_NAMES[joint],
            });
        }
        let (no, np, nt) = (self.num_obs(), self.num_privileged_obs(), self.kind.rewards().len());
        let step_one = |((((((e, a), o), p), (t, f)), (r, (d, to))), paused): Row<'_>| {
            if *paused {
                (*r, *d, *to) = (0.0, 0.0, 0.0);
                t.fill(0.0);
                return;
            }
            let StepResult { reward, done, time_out } = e.step(a, o, p, t, f);
            *r = reward;
            *d = done as u8 as f32;
            *to = time_out as u8 as f32;
        };
        // The same rows, zipped in parallel or on this thread (see `Workers`).
        match self.workers.pool() {
            Some(pool) => pool.install(|| {
                self.envs
                    .par_iter_mut()
                    .zip(actions.par_chunks(NUM_JOINTS))
                    .zip(b.obs.par_chunks_mut(no))
                    .zip(b.privileged.par_chunks_mut(np))
                    .zip(b.terms.par_chunks_mut(nt).zip(self.final_obs.par_chunks_mut(no)))
                    .zip(b.rewards.par_iter_mut().zip(b.dones.par_iter_mut().zip(b.time_outs.par_iter_mut())))
                    .zip(paused.par_iter())
                    .for_each(step_one)
            }),
            None => self
                .envs
                .iter_mut()
                .zip(actions.chunks(NUM_JOINTS))
                .zip(b.obs.chunks_mut(no))
                .zip(b.privileged.chunks_mut(np))
                .zip(b.terms.chunks_mut(nt).zip(self.final_obs.chunks_mut(no)))
                .zip(b.rewards.iter_mut().zip(b.dones.iter_mut().zip(b.time_outs.iter_mut())))
                .zip(paused.iter())
                .for_each(step_one),
        }
        Ok(())
    }

    /// Per env (`num_envs × num_obs`), the actor observation of the state that ended its last
    /// episode, written by the step that ended it (noise-free); the step's `obs` already holds the
    /// next episode's first observation (gymnasium's same-step autoreset).
    pub fn final_obs(&self) -> &[f32] {
        &self.final_obs
    }

    /// Sets every env's episode counter (e.g. random initial lengths for training).
    pub fn set_episode_lengths(&mut self, lengths: &[u32]) -> Result<()> {
        if lengths.len() != self.num_envs() {
            return Err(SimError::Length { what: "episode lengths", expected: self.num_envs(), got: lengths.len() });
        }
        for (e, &n) in self.envs.iter_mut().zip(lengths) {
            e.set_episode_len(n);
        }
        Ok(())
    }

    /// The raw goal of every env (num_envs × goal_dim): command, or target positions.
    pub fn goals(&self) -> Vec<f32> {
        let c = self.kind.goal_dim();
        let mut out = vec![0.0; self.num_envs() * c];
        for (e, o) in self.envs.iter().zip(out.chunks_mut(c)) {
            e.write_raw_goal(o);
        }
        out
    }

    /// Holds the caller's goals (num_envs × goal_dim, in the units of [`VecEnv::goals`]) instead
    /// of sampling, across goal switches and resets, until [`VecEnv::release_goals`]. Skills only.
    pub fn set_goals(&mut self, goals: &[f32]) -> Result<()> {
        let EnvKind::Skill(skill) = self.kind else {
            return Err(SimError::Config(format!(
                "{} is a task: its goal comes from the task, set_goals takes skill goals only",
                self.kind.name()
            )));
        };
        let c = self.kind.goal_dim();
        if goals.len() != self.num_envs() * c {
            return Err(SimError::Length { what: "goals", expected: self.num_envs() * c, got: goals.len() });
        }
        if let Some(k) = goals.iter().position(|g| !g.is_finite()) {
            return Err(SimError::Config(format!("goal of env {} is not finite ({})", k / c, goals[k])));
        }
        for (e, g) in self.envs.iter_mut().zip(goals.chunks(c)) {
            e.hold_goal(Some(skill.goal_from_raw(g)));
        }
        Ok(())
    }

    /// Goes back to sampling goals (from the next switch or reset on).
    pub fn release_goals(&mut self) {
        for e in &mut self.envs {
            e.hold_goal(None);
        }
    }

    pub fn episode_lengths(&self) -> Vec<u32> {
        self.envs.iter().map(|e| e.episode_len()).collect()
    }
}
