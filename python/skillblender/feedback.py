"""A blender that reads its own previous output: the task observation followed by the previous
step's clamped subgoals and per-joint weights, zero at an episode's first step.

Why: a blender network without memory has to read a script's phase (BoxPush: side-step, stand,
push, and a push that latches once the hand is behind the cube) from the observation alone, and
averages over the phases it cannot tell apart (docs/scripted-blenders.md, "Imitating the BoxPush script"). Its own last
weights and subgoals tell it which phase it was in.

`BlenderFeedback` wraps a task env (after any mirror: the feedback is in the frame the network
runs in): its `obs` is [task observation | feedback]; the caller hands it each step's weights and
subgoals (`remember`) before stepping. The export writes `blend.feedback: true` and the layout's
`feedback` block into policy.json; `sb-eval`'s Rust inference (crates/sb-blend/src/feedback.rs)
keeps the same state per rollout, telling an episode's first step by its gait clock where this
wrapper reads the env's done flags (tests/test_feedback.py pins the two together).

    env = BlenderFeedback(MirroredEpisodes(sb.make("box_push", 64), "left_pushes"), subgoal_dim=9, skills=2)
    obs, _ = env.reset()                  # obs[:, env.task_obs_dim:] == 0
    env.remember(weights, subgoals)       # what the blender output for obs
    obs, *_ = env.step(actions)           # obs now ends with them
"""
from __future__ import annotations

import numpy as np

from .env import EnvWrapper


def feedback_dim(subgoal_dim: int, skills: int, num_joints: int = 19) -> int:
    """Width of the feedback block: [subgoals | weights, skill-major]."""
    return subgoal_dim + skills * num_joints


class BlenderFeedback(EnvWrapper):
    """A task `VecEnv` (or a wrapper of one) whose observation ends with the blender's previous
    weights and subgoals. `obs` is this wrapper's own buffer, overwritten by every `reset()` and
    `step()` (the env's aliasing rule); everything else is the env's."""

    def __init__(self, env, subgoal_dim: int, skills: int, num_joints: int = 19):
        if "clock" not in env.obs_layout:
            # sb-eval tells an episode's first step by the gait clock (crates/sb-blend/src/feedback.rs)
            raise ValueError(f"{env.name} observes no gait clock: a blender with feedback cannot tell its "
                             "episodes' first steps")
        super().__init__(env)
        self.task_obs_dim = env.num_obs
        self.subgoal_dim, self.weight_dim = subgoal_dim, skills * num_joints
        self.feedback_dim = feedback_dim(subgoal_dim, skills, num_joints)
        self.obs = np.zeros((env.num_envs, self.task_obs_dim + self.feedback_dim), np.float32)
        self._next = np.zeros((env.num_envs, self.feedback_dim), np.float32)
        self.obs[:, :self.task_obs_dim] = env.obs

    @property
    def num_obs(self) -> int:
        return self.task_obs_dim + self.feedback_dim

    @property
    def obs_layout(self) -> dict:
        return {**self.env.obs_layout, "feedback": slice(self.task_obs_dim, self.num_obs)}

    def remember(self, weights, subgoals) -> None:
        """This step's blender output, for the next observation: weights [N, K, J], clamped
        subgoals [N, Σ goal] (numpy or torch)."""
        w = np.asarray(weights, np.float32).reshape(self.env.num_envs, -1)
        g = np.asarray(subgoals, np.float32).reshape(self.env.num_envs, -1)
        if (g.shape[1], w.shape[1]) != (self.subgoal_dim, self.weight_dim):
            raise ValueError(f"feedback of {g.shape[1]} subgoals and {w.shape[1]} weights per env, expected "
                             f"{self.subgoal_dim} and {self.weight_dim}")
        self._next[:, :self.subgoal_dim], self._next[:, self.subgoal_dim:] = g, w

    def reset(self):
        _, privileged = self.env.reset()
        self._next[:] = 0.0
        self.obs[:, :self.task_obs_dim] = self.env.obs
        self.obs[:, self.task_obs_dim:] = 0.0
        return self.obs, privileged

    def step(self, actions):
        task_obs, privileged, rewards, dones, info = self.env.step(actions)
        self.obs[:, :self.task_obs_dim] = task_obs
        self.obs[:, self.task_obs_dim:] = self._next
        self.obs[np.asarray(dones, bool), self.task_obs_dim:] = 0.0  # a new episode starts from nothing
        return self.obs, privileged, rewards, dones, info

    def __repr__(self) -> str:
        return f"BlenderFeedback({self.env!r})"
