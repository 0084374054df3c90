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

    def __init__(self, env: VecEnv):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_length
        self.device = "cpu"
        self.cfg = {"env": env.name, "num_envs": env.num_envs, "dt": env.dt, "seed": env.seed}
        env.reset()

    # The runner sets this to randomise initial episode lengths; the counters live in Rust.
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(self.env.episode_lengths.astype(np.int64))

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.env.episode_lengths = value.cpu().numpy()

    def _obs(self) -> TensorDict:
        return TensorDict(
            {"policy": torch.from_numpy(self.env.obs.copy()),
             "critic": torch.from_numpy(self.env.privileged_obs.copy())},
            batch_size=[self.num_envs])

    def get_observations(self) -> TensorDict:
        return self._obs()

    def step(self, actions: torch.Tensor):
        _, _, rewards, dones, info = self.env.step(actions.detach().cpu().numpy())
        extras = {
            "time_outs": torch.from_numpy(info["time_outs"].copy()),
            "log": {f"/reward/{k}": v for k, v in info["rewards"].items()},
        }
        return self._obs(), torch.from_numpy(rewards.copy()), torch.from_numpy(dones.copy()), extras
