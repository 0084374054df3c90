"""The batched env (a skill or a task): a thin layer over the Rust core (`skillblender._native`).

Aliasing rule (zero-copy): `obs`, `privileged_obs`, `rewards`, `dones` and the arrays in `info`
are numpy **views of Rust-owned buffers**. They keep the same memory for the env's whole life and
are overwritten in place by the next `reset()` or `step()`. Copy (`arr.copy()`) anything you want to
keep across steps; wrapping them with `torch.from_numpy` is also zero-copy and shares the rule.
"""

from __future__ import annotations

import numpy as np

from . import _native
from .paths import default_urdf


def list_envs() -> list[str]:
    """Names accepted by `make`."""
    return list(_native.list_envs())


def env_spec(name: str) -> dict:
    """The facts of env `name` from its Rust spec, without building it: `kind` ("skill" or
    "task"), `goal_dim`, `episode_s`, `goal_period_s`, `action_scale`, `policy_dt`, and
    `subgoal_clamp` (a skill) or `skills` (a task's skills, in blending order). KeyError if unknown."""
    spec = dict(_native.env_spec(name))
    spec["policy_dt"] = round(float(spec["policy_dt"]), 6)  # an f32 in Rust: 0.02, not 0.0199999…
    return spec


def check_seed(seed) -> None:
    """A seed is an integer in [0, 2**64), not truncated: `seed=1.5` would run seed 1 while the
    caller's records said 1.5. ValueError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")


def make(name: str, num_envs: int, seed: int = 0, threads: int | None = None, urdf=None, **overrides) -> VecEnv:
    """Build `num_envs` independent envs of skill or task `name`.

    threads: rayon worker threads (default: all cores). overrides: named settings of the Rust
    `EnvConfig` (e.g. `obs_noise=False`, `push_interval_s=0`, `episode_s=10`); unknown names raise.
    """
    if name not in list_envs():
        raise KeyError(f"unknown env {name!r} (known: {', '.join(list_envs())})")
    if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    if threads is not None and (not isinstance(threads, (int, np.integer)) or threads < 1):
        raise ValueError(f"threads must be a positive integer or None, got {threads!r}")
    check_seed(seed)
    values = {}
    for k, v in overrides.items():
        if not isinstance(v, (bool, int, float, np.number)):
            raise TypeError(f"override {k}={v!r} must be a number or bool")
        values[k] = float(v)
    native = _native.VecEnv(
        name, int(num_envs), str(urdf or default_urdf()), int(seed), None if threads is None else int(threads), values
    )
    return VecEnv(native, int(seed))


class VecEnv:
    """`num_envs` envs stepped together; finished envs reset themselves inside `step`."""

    def __init__(self, native, seed: int):
        self._env = native
        self.seed = seed
        self.name: str = native.name
        self.num_envs: int = native.num_envs
        self.num_obs: int = native.num_obs
        self.num_privileged_obs: int = native.num_privileged_obs
        self.num_actions: int = native.num_actions
        self.dt: float = round(float(_native.POLICY_DT), 6)
        self.max_episode_length: int = native.max_episode_length
        self.joint_names: list[str] = list(native.joint_names)
        self.reward_names: list[str] = list(native.reward_names)
        self.obs_layout: dict[str, slice] = {n: slice(a, b) for n, a, b in native.obs_layout}
        # A task env names the skills its blender composes, in blend order; empty for a skill.
        self.task_skills: list[str] = list(native.task_skills)
        # How a goal is written into the goal block: {"meaning": words with units and frame,
        # "goal_scale": block = goal_scale * that quantity}; exported into policy.json.
        meaning, scale = native.goal_encoding
        self.goal_encoding: dict = {"meaning": meaning, "goal_scale": [float(v) for v in scale]}
        # Views fetched once: the memory never moves.
        self.obs = native.obs
        self.privileged_obs = native.privileged_obs
        self.rewards = native.rewards
        self.dones = native.dones
        self.time_outs = native.time_outs
        self.reward_terms = native.reward_terms

    def reset(self):
        """Reset every env; returns (obs, privileged_obs) views."""
        self._env.reset()
        return self.obs, self.privileged_obs

    def _check_actions(self, actions) -> np.ndarray:
        if isinstance(actions, np.ndarray):
            a = actions
        elif hasattr(actions, "detach") and hasattr(actions, "numpy"):  # a torch tensor
            a = actions.detach().cpu().numpy()
        else:
            try:
                a = np.asarray(actions)
            except Exception as e:  # noqa: BLE001 - any conversion failure is a type problem
                raise TypeError(f"actions must be array-like, got {type(actions).__name__}") from e
        if a.dtype == object or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
            raise TypeError(f"actions must be a real numeric array, got dtype {a.dtype}")
        if a.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.num_actions}), got {a.shape}")
        if a.dtype != np.float32 or not a.flags.c_contiguous:
            a = np.ascontiguousarray(a, dtype=np.float32)  # one conversion; float32 C arrays go in as they are
        return a

    def step(self, actions, paused=None):
        """Apply one action per env. Returns (obs, privileged_obs, rewards, dones, info); all arrays
        are the env's own buffers (see the module docstring). `info` holds `time_outs` and the mean
        of every dt-scaled reward term over the envs (`info["rewards"][name]`). `paused` (bool per
        env): those envs are not stepped (observation kept; reward, done, time-out 0)."""
        if paused is None:
            self._env.step(self._check_actions(actions))
        else:
            paused = np.ascontiguousarray(paused, dtype=bool)
            if paused.shape != (self.num_envs,):
                raise ValueError(f"paused must have shape ({self.num_envs},), got {paused.shape}")
            self._env.step(self._check_actions(actions), paused)
        terms = self.reward_terms.mean(axis=0)
        info = {"time_outs": self.time_outs, "rewards": {n: float(v) for n, v in zip(self.reward_names, terms)}}
        return self.obs, self.privileged_obs, self.rewards, self.dones, info

    def state(self) -> dict:
        """Per-env simulator state (copies): base pose/velocities, q, q̇, τ, link poses, foot contacts."""
        return self._env.state()

    def render(self, env_ids=None, width: int = 480, height: int = 360) -> np.ndarray:
        """RGB pictures of envs `env_ids` (default: all) as (len, height, width, 3) uint8, gymnasium's
        `rgb_array`: the current state replayed in MuJoCo's offscreen renderer (needs the `render`
        extra; see `skillblender.render`). Reaching's wrist targets are drawn as spheres."""
        from .renderer import Renderer, reach_markers

        ids = range(self.num_envs) if env_ids is None else [int(i) for i in np.atleast_1d(env_ids)]
        if any(not 0 <= i < self.num_envs for i in ids):
            raise IndexError(f"env_ids must lie in [0, {self.num_envs})")
        state = self.state()
        key = (width, height)
        if getattr(self, "_renderer_key", None) != key:
            self._renderer = Renderer(self.joint_names, state["objects"], width, height)
            self._renderer_key = key
        goals = self.goals()
        return np.stack([self._renderer.frame(state, i, reach_markers(self, goals, i)) for i in ids])

    def final_obs(self) -> np.ndarray:
        """The observation that ended each env's last episode (a copy, num_envs × num_obs, without
        observation noise): after a step with `dones[i]`, row i is the terminal observation, while
        `obs[i]` is already the next episode's first (the env resets itself inside `step`)."""
        return self._env.final_obs()

    def goals(self) -> np.ndarray:
        """Current raw goal of every env (a copy): walking (vx, vy, ωz); reaching the left and right
        wrist targets (6); squatting the pelvis height (1); stepping the foot xy targets (4)."""
        return self._env.goals()

    def set_goals(self, goals) -> None:
        """Hold these goals (num_envs × goal_dim, in the units of `goals()`) instead of sampling
        them, across goal switches and resets, until `release_goals()`. Walking takes body-frame
        (vx, vy, ωz) in m/s and rad/s. Skills only (a task's goal comes from the task)."""
        self._env.set_goals(np.ascontiguousarray(goals, dtype=np.float32))

    def release_goals(self) -> None:
        """Go back to sampling goals, from the next goal switch or reset on."""
        self._env.release_goals()

    @property
    def episode_lengths(self) -> np.ndarray:
        return self._env.episode_lengths()

    @episode_lengths.setter
    def episode_lengths(self, lengths) -> None:
        self._env.set_episode_lengths(np.ascontiguousarray(lengths, dtype=np.uint32))

    def __repr__(self) -> str:
        return (
            f"VecEnv({self.name!r}, num_envs={self.num_envs}, num_obs={self.num_obs}, "
            f"num_privileged_obs={self.num_privileged_obs}, dt={self.dt})"
        )


class EnvWrapper:
    """A view of a `VecEnv` (or of another wrapper): what it does not define is the env's, and
    setting `episode_lengths` sets the env's."""

    def __init__(self, env):
        self.env = env

    def __getattr__(self, name):
        if name == "env":  # not set yet: no recursion
            raise AttributeError(name)
        return getattr(self.env, name)

    @property
    def episode_lengths(self) -> np.ndarray:
        return self.env.episode_lengths

    @episode_lengths.setter
    def episode_lengths(self, lengths) -> None:
        self.env.episode_lengths = lengths
