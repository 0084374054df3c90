"""Stable-Baselines3 on the batched env: `VecEnv` is an SB3 `VecEnv` over one Rust batch (all
envs stepped together, GIL released), so SB3's algorithms and wrappers (`VecNormalize`,
`VecMonitor`, …) run on it directly instead of on one Rust batch of size 1 per env.

    from stable_baselines3 import PPO
    from skillblender.sb3 import VecEnv
    model = PPO("MlpPolicy", VecEnv("h1_reaching", num_envs=64), n_steps=64).learn(100_000)

SB3's conventions: finished envs reset in the same step, the terminal observation is in
`infos[i]["terminal_observation"]` and a time-limit end is marked `infos[i]["TimeLimit.truncated"]`.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv as Sb3VecEnv

from .env import make
from .gym import _spaces


class VecEnv(Sb3VecEnv):
    """`num_envs` envs of skill or task `name` (overrides as `skillblender.make`'s)."""

    def __init__(self, name: str, num_envs: int, seed: int = 0, threads: int | None = None, **overrides):
        self._args = (name, num_envs, threads, overrides)
        self.native = make(name, num_envs, seed=seed, threads=threads, **overrides)
        obs, act = _spaces(self.native)
        super().__init__(num_envs, obs, act)
        self._actions = None
        self._seed = None

    def reset(self):
        if self._seed is not None:  # seed(s) asks for a fresh batch from that seed at the next reset
            name, n, threads, overrides = self._args
            self.native = make(name, n, seed=self._seed, threads=threads, **overrides)
            self._seed = None
        obs, _ = self.native.reset()
        return obs.copy()

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        obs, _, rew, dones, info = self.native.step(self._actions)
        done = dones > 0
        infos = [{} for _ in range(self.num_envs)]
        if done.any():
            final = self.native.final_obs()
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = final[i]
                infos[i]["TimeLimit.truncated"] = bool(info["time_outs"][i] > 0)
        return obs.copy(), rew.copy(), done, infos

    def seed(self, seed: int | None = None):
        self._seed = None if seed is None else int(seed)
        return [self._seed] * self.num_envs

    def close(self) -> None:
        self.native = None

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise AttributeError(f"the Rust batch has no per-env {method_name}(); use VecEnv.native")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))
