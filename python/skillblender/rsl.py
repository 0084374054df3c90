"""Adapter from `skillblender.VecEnv` to rsl-rl-lib's `VecEnv` interface (torch on CPU)."""
from __future__ import annotations

import numpy as np
import torch
from rsl_rl.env import VecEnv as RslVecEnv
from tensordict import TensorDict

from .env import VecEnv


class RslRlEnv(RslVecEnv):
    """rsl-rl keeps the observation tensor it is given *by reference* in its rollout storage, so
    observations are handed over as copies of our in-place buffers (rewards and dones are cloned by
    rsl-rl itself, but copying 3 small vectors costs nothing and keeps the rule simple)."""

    def __init__(self, env: VecEnv, teacher=None):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_length
        self.device = "cpu"
        self.cfg = {"env": env.name, "num_envs": env.num_envs, "dt": env.dt, "seed": env.seed}
        # A task's scripted blender (`_native.ScriptedBlender`): every observation then carries its
        # outputs for that state, [weights | subgoals], as the group "teacher" (teacher.py).
        self.teacher = teacher
        env.reset()
        self._label()

    def _label(self) -> None:
        """The script's outputs for the current observations; called once per state, in order, since
        the script keeps each env's phase (walk, settle, reach) between calls."""
        if self.teacher is not None:
            from .mirror import script_labels

            _, w, g = script_labels(self.teacher, self.env)
            self.labels = torch.from_numpy(np.concatenate([w.reshape(len(w), -1), g], axis=1))

    # The runner sets this to randomise initial episode lengths; the counters live in Rust.
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(self.env.episode_lengths.astype(np.int64))

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.env.episode_lengths = value.cpu().numpy()

    def _obs(self) -> TensorDict:
        groups = {"policy": torch.from_numpy(self.env.obs.copy()),
                  "critic": torch.from_numpy(self.env.privileged_obs.copy())}
        if self.teacher is not None:
            groups["teacher"] = self.labels
        return TensorDict(groups, batch_size=[self.num_envs])

    def get_observations(self) -> TensorDict:
        return self._obs()

    def step(self, actions: torch.Tensor):
        _, _, rewards, dones, info = self.env.step(actions.detach().cpu().numpy())
        self._label()
        extras = {
            "time_outs": torch.from_numpy(info["time_outs"].copy()),
            "log": {f"reward/{k}": v for k, v in info["rewards"].items()},
        }
        return self._obs(), torch.from_numpy(rewards.copy()), torch.from_numpy(dones.copy()), extras


class BlendingEnv(RslRlEnv):
    """A task env whose actions are a blender's outputs ([subgoals | weight logits]): each step
    blends the frozen skills' actions (no gradients) and steps the task env with them. For
    `BlenderOutputModel`, which puts PPO's exploration noise on the blender's outputs."""

    def __init__(self, env: VecEnv, skills: list[str], task_goal_dim: int, per_joint: bool = True, teacher=None):
        from .blend import output_dim
        from .hierarchical import frozen_skills

        super().__init__(env, teacher)
        self.blend_skills = [f.as_blend_skill() for f in frozen_skills(skills)]
        self.task_goal_dim, self.per_joint, self.num_joints = task_goal_dim, per_joint, env.num_actions
        self.num_actions = output_dim(self.blend_skills, env.num_actions, per_joint)

    def step(self, actions: torch.Tensor):
        from .blend import blend_torch

        with torch.no_grad():
            obs = torch.from_numpy(self.env.obs)  # read before the step overwrites it
            joints, _, _ = blend_torch(actions.detach(), obs, self.task_goal_dim, self.blend_skills,
                                       self.num_joints, self.per_joint)
        return super().step(joints)
