"""gymnasium interfaces to the batched env, for Stable-Baselines3, CleanRL, skrl and the rest.

    import skillblender.gym as sbg
    envs = sbg.VectorEnv("h1_walking", num_envs=64)      # gymnasium.vector.VectorEnv
    obs, info = envs.reset(seed=0)
    obs, rew, terminated, truncated, info = envs.step(envs.action_space.sample())
    env = sbg.Env("h1_reaching")                          # one env: gymnasium.Env (check_env passes)

Differences from `skillblender.make` (whose `step` returns `(obs, privileged_obs, rewards, dones,
info)`, the same length as gymnasium's tuple but another meaning):
- `step` returns `(obs, reward, terminated, truncated, info)`: terminated = the episode ended by a
  termination (a fall), truncated = by its time limit;
- the arrays returned are copies (the native env overwrites its buffers in place);
- the critic's privileged observation is in `info["privileged_obs"]`, the dt-scaled reward terms
  (one value per env) in `info["reward_terms"]`;
- `VectorEnv` resets finished envs in the same step by default (gymnasium 1.x
  `AutoresetMode.SAME_STEP`): the returned observation of a finished env is its next episode's
  first, and its terminal one is in `info["final_obs"]` (masked by `info["_final_obs"]`), without
  observation noise. `autoreset_mode="next_step"` (`AutoresetMode.NEXT_STEP`, what gymnasium's
  vector wrappers such as `NormalizeObservation` and CleanRL's scripts expect) returns the terminal
  observation, and on the next step that env ignores its action and returns its next episode's
  first observation with reward 0 (it is not stepped);
- `reset(seed=s)` rebuilds the batch with seed `s`: same seed, same episodes. A list of seeds is
  accepted in the form gymnasium makes of one (`[s, s + 1, …]`): the batch draws every env from
  one seed.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from .env import make

# Observations and actions are clipped to ±18 by the env (the official obs and action clip). The
# action is a joint-target offset (× 0.25 rad) under the official PD gains: zero actions hold the
# default pose, which those gains cannot carry (the robot falls within about 2 s), and
# `action_space.sample()` (uniform in ±18) falls within a few steps. Neither is a broken simulator.
CLIP = 18.0


def _spaces(native):
    obs = spaces.Box(-CLIP, CLIP, (native.num_obs,), np.float32)
    act = spaces.Box(-CLIP, CLIP, (native.num_actions,), np.float32)
    return obs, act


class VectorEnv(gymnasium.vector.VectorEnv):
    """`num_envs` envs of skill or task `name` as one gymnasium vector env (see the module doc)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}

    def __init__(
        self,
        name: str,
        num_envs: int,
        seed: int = 0,
        threads: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.SAME_STEP,
        **overrides,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        modes = {"same_step": AutoresetMode.SAME_STEP, "next_step": AutoresetMode.NEXT_STEP}
        mode = modes.get(autoreset_mode, autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
        if mode not in modes.values():
            raise ValueError(f"autoreset_mode must be same_step or next_step, not {autoreset_mode!r}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self._pending = np.zeros(num_envs, bool)  # next-step mode: envs that show their reset next
        self.render_mode = render_mode
        self._args = (name, num_envs, threads, overrides)
        self._env = make(name, num_envs, seed=seed, threads=threads, **overrides)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces(self._env)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.spec = None

    @property
    def native(self):
        """The underlying `skillblender.VecEnv` (layouts, goals, `set_goals`, state)."""
        return self._env

    def render(self):
        """One (H, W, 3) uint8 picture per env when `render_mode="rgb_array"`, else None."""
        return None if self.render_mode is None else tuple(self._env.render())

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if seed is not None:
            if not isinstance(seed, (int, np.integer)):
                seeds = [int(s) for s in seed]
                if not seeds or seeds != list(range(seeds[0], seeds[0] + len(seeds))):
                    raise ValueError("this batch draws every env from one seed: pass an int, or [s, s + 1, …]")
                seed = seeds[0]
            name, n, threads, overrides = self._args
            self._env = make(name, n, seed=int(seed), threads=threads, **overrides)
            self.action_space.seed(int(seed))
        obs, priv = self._env.reset()
        self._pending[:] = False
        return obs.copy(), {"privileged_obs": priv.copy()}

    def step(self, actions):
        next_step = self.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        paused = self._pending.copy() if next_step and self._pending.any() else None
        obs, priv, rew, dones, info = self._env.step(actions, paused=paused)  # VecEnv checks type and shape
        done = dones > 0
        truncated = info["time_outs"] > 0
        terminated = done & ~truncated
        terms = self._env.reward_terms
        infos = {
            "privileged_obs": priv.copy(),
            "reward_terms": {n: terms[:, k].copy() for k, n in enumerate(self._env.reward_names)},
        }
        obs = obs.copy()
        if done.any() and next_step:  # the terminal observation now, the next episode's first next step
            obs[done] = self._env.final_obs()[done]
        elif done.any():
            infos["final_obs"] = np.where(done[:, None], self._env.final_obs(), 0.0).astype(np.float32)
            infos["_final_obs"] = done.copy()
        self._pending = done
        return obs, rew.copy(), terminated, truncated, infos

    def close_extras(self, **kwargs):
        self._env = None


class Env(gymnasium.Env):
    """One env of skill or task `name` as a gymnasium env (for single-env libraries and
    `gymnasium.utils.env_checker.check_env`). After `terminated` or `truncated`, call `reset()`."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, name: str, seed: int = 0, threads: int | None = 1, render_mode: str | None = None, **overrides):
        self._vec = VectorEnv(name, 1, seed=seed, threads=threads, render_mode=render_mode, **overrides)
        self.render_mode = render_mode
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space

    @property
    def native(self):
        return self._vec.native

    def render(self):
        """The current state as an (H, W, 3) uint8 picture when `render_mode="rgb_array"`, else None."""
        return None if self.render_mode is None else self._vec.native.render([0])[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self._vec.reset(seed=seed)
        return obs[0], {"privileged_obs": info["privileged_obs"][0]}

    def step(self, action):
        obs, rew, terminated, truncated, info = self._vec.step(np.asarray(action)[None])
        # The batch has already started the next episode: report the one that ended.
        ob = info["final_obs"][0] if "final_obs" in info else obs[0]
        return (
            ob,
            float(rew[0]),
            bool(terminated[0]),
            bool(truncated[0]),
            {
                "privileged_obs": info["privileged_obs"][0],
                "reward_terms": {n: float(v[0]) for n, v in info["reward_terms"].items()},
            },
        )


def register_envs() -> None:
    """`gymnasium.make("skillblender/<env>-v0")` and `gymnasium.make_vec(...)` for every skill and
    task, once `skillblender.gym` is imported (overrides as keyword arguments); a task declared
    later (`skillblender.declare_task`) is registered when it is declared."""
    from .env import list_envs

    for name in list_envs():
        env_id = f"skillblender/{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="skillblender.gym:Env",
                kwargs={"name": name},
                vector_entry_point="skillblender.gym:VectorEnv",
            )


register_envs()
