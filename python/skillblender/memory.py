"""A blender that remembers its episode: the observation ends with the task goal block as it was
at the episode's first step and the time into the episode, min(t, horizon) / horizon.

Why: BoxPush's script aims its push once, at the episode's first step (a cube that starts near
the table's edge is pushed to a goal shifted forward), and runs its phases on a clock (side-step,
stand, push). A network that sees only the present cannot tell the aim once the cube has moved,
nor the phase (docs/scripted-blenders.md, "Imitating the BoxPush script").

`EpisodeMemory` wraps a task env (after any mirror: the goal block remembered is
the one the network sees): its `obs` is [inner observation | memory]. The export writes
`blend.memory: {"horizon_s": ...}` into policy.json; `sb-eval`'s Rust inference
(crates/sb-blend/src/memory.rs) keeps the same state per rollout, telling an episode's first
step by its gait clock where this wrapper reads the env's done flags (tests/test_memory.py pins
the two together).

    env = EpisodeMemory(MirroredEpisodes(sb.make("box_push", 64), "left_pushes"), horizon_s=2.5)
    obs, _ = env.reset()          # obs[:, -10:-1] == the goal block, obs[:, -1] == 0
    obs, *_ = env.step(actions)   # the same goal block, time 1 / 125
"""

from __future__ import annotations

import numpy as np

from .env import EnvWrapper

# BoxPush's evaluation episode (2.5 s): past it, time adds nothing the blender is judged on.
DEFAULT_HORIZON_S = 2.5


class EpisodeMemory(EnvWrapper):
    """A task `VecEnv` (or a wrapper of one) whose observation ends with [the goal block at the
    episode's first step | time / horizon, at most 1]. `obs` is this wrapper's own buffer,
    overwritten by every `reset()` and `step()` (the env's aliasing rule)."""

    def __init__(self, env, horizon_s: float = DEFAULT_HORIZON_S):
        layout = env.obs_layout
        if "clock" not in layout:
            # sb-eval tells an episode's first step by the gait clock (crates/sb-blend/src/memory.rs)
            raise ValueError(
                f"{env.name} observes no gait clock: a blender with memory cannot tell its episodes' first steps"
            )
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise ValueError(f"memory horizon_s must be a positive time, got {horizon_s}")
        super().__init__(env)
        self.horizon_s = float(horizon_s)
        self._horizon_steps = self.horizon_s / env.dt
        self._goal = layout["goal"]
        self.inner_obs_dim = env.num_obs
        self.memory_dim = self._goal.stop - self._goal.start + 1
        self.obs = np.zeros((env.num_envs, self.inner_obs_dim + self.memory_dim), np.float32)
        self._steps = np.zeros(env.num_envs)
        self._start(np.ones(env.num_envs, bool))

    @property
    def task_obs_dim(self) -> int:
        return getattr(self.env, "task_obs_dim", self.inner_obs_dim)

    @property
    def num_obs(self) -> int:
        return self.inner_obs_dim + self.memory_dim

    @property
    def obs_layout(self) -> dict:
        return {**self.env.obs_layout, "memory": slice(self.inner_obs_dim, self.num_obs)}

    def _start(self, rows: np.ndarray) -> None:
        """Copies the inner observation in and starts the episodes of `rows` now."""
        inner = self.env.obs
        self.obs[:, : self.inner_obs_dim] = inner
        self.obs[rows, self.inner_obs_dim : -1] = inner[rows, self._goal]
        self._steps[rows] = 0
        self.obs[:, -1] = np.minimum(self._steps, self._horizon_steps) / self._horizon_steps

    def reset(self):
        _, privileged = self.env.reset()
        self._start(np.ones(self.num_envs, bool))
        return self.obs, privileged

    def step(self, actions):
        _, privileged, rewards, dones, info = self.env.step(actions)
        self._steps += 1
        self._start(np.asarray(dones, bool))
        return self.obs, privileged, rewards, dones, info

    def __repr__(self) -> str:
        return f"EpisodeMemory({self.env!r}, horizon_s={self.horizon_s})"
