"""Training a skill for the blend it will serve in: its legs driven by a frozen walking policy.

A blender that puts the legs on walking and an arm on reaching (BoxPush: step while the hand
pushes) asks reaching to work with legs it does not drive, and reaching was trained driving its
own torso and legs: in such blends its hand gets behind the cube in 5–11 of 60 rollouts, against
32–43 when it drives every joint (docs/scripted-blenders.md, "Stepping for the push"). With
`sb-train skill h1_reaching --legs-on-walking <walking policy>`, a share of the episodes hands
the leg joints (hips, knees, ankles) to that walking policy: it stands, or, in half of those
episodes, steps once with a command held for 0.6–1.2 s from a random moment, as a blender's
side-step would. The skill's own leg actions are ignored there (its observation shows the
applied ones, as under a blend); everything else trains as usual. The walking policy sees what it
sees in a task env: its command (scaled by its `goal_scale`), the gait clock of the episode, and
the shared proprioception.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from .hierarchical import FrozenSkill
from .rsl import RslRlEnv

# Gait cycle of the walking skill's clock (s): sb-sim `context::Gait::CYCLE_S`, pinned by a test
# against a task env's clock observation.
GAIT_CYCLE_S = 0.64
# The side-steps of the composed episodes: share, start (s), duration (s), command box (m/s).
STEP_SHARE, STEP_START_S, STEP_S = 0.5, (0.0, 2.0), (0.6, 1.2)
STEP_VX, STEP_VY = (-0.3, 0.5), (-0.5, 0.5)


def gait_clock(episode_steps: np.ndarray, dt: float) -> np.ndarray:
    """(sin, cos) of the walking skill's gait phase after `episode_steps` policy steps."""
    phase = 2.0 * np.pi * episode_steps * dt / GAIT_CYCLE_S
    return np.stack([np.sin(phase), np.cos(phase)], axis=1).astype(np.float32)


class LegsOnWalkingEnv(RslRlEnv):
    """A skill env in which, per episode with probability `share`, a frozen walking policy drives
    the leg joints (the rest of PPO's actions apply as usual)."""

    def __init__(self, env, walking_dir: str | Path, share: float, seed: int = 0):
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"legs-on-walking share must be in [0, 1], got {share}")
        self.walking = FrozenSkill(Path(walking_dir))
        if self.walking.name != "h1_walking":
            raise ValueError(f"{walking_dir} is a {self.walking.name} policy, not h1_walking")
        tail = env.obs_layout["goal"].stop
        if self.walking.obs_dim != self.walking.goal_dim + 2 + env.num_obs - tail:
            raise ValueError(
                f"{walking_dir}: its observation ({self.walking.obs_dim}) is not a command, a clock "
                f"and {env.name}'s {env.num_obs - tail} shared values"
            )
        names = self.walking.meta["joint_names"]
        self.legs = np.array([i for i, n in enumerate(names) if any(k in n for k in ("hip", "knee", "ankle"))])
        self.goal_scale = np.asarray(self.walking.meta["goal"]["goal_scale"], np.float32)
        self.share, self.tail = share, tail
        self.rng = np.random.default_rng(seed)
        n = env.num_envs
        self.composed = np.zeros(n, bool)
        self.command = np.zeros((n, 3), np.float32)
        self.step_window = np.zeros((n, 2), np.int64)  # [start, end) policy steps of the side-step
        super().__init__(env)
        self._new_episodes(np.arange(n))

    def _new_episodes(self, ids: np.ndarray) -> None:
        k = len(ids)
        self.composed[ids] = self.rng.random(k) < self.share
        steps = self.rng.random(k) < STEP_SHARE
        self.command[ids] = 0.0
        self.command[ids, 0] = np.where(steps, self.rng.uniform(*STEP_VX, k), 0.0)
        self.command[ids, 1] = np.where(steps, self.rng.uniform(*STEP_VY, k), 0.0)
        start = self.rng.uniform(*STEP_START_S, k) / self.env.dt
        self.step_window[ids, 0] = start.astype(np.int64)
        self.step_window[ids, 1] = (start + self.rng.uniform(*STEP_S, k) / self.env.dt).astype(np.int64)

    def walking_obs(self, ids: np.ndarray) -> np.ndarray:
        t = self.env.episode_lengths[ids]
        active = (t >= self.step_window[ids, 0]) & (t < self.step_window[ids, 1])
        command = np.where(active[:, None], self.command[ids], 0.0) * self.goal_scale
        obs = self.env.obs[ids]
        return np.concatenate([command.astype(np.float32), gait_clock(t, self.env.dt), obs[:, self.tail :]], axis=1)

    def step(self, actions: torch.Tensor):
        ids = np.flatnonzero(self.composed)
        if len(ids):
            actions = actions.detach().clone()
            with torch.no_grad():
                legs = self.walking(torch.from_numpy(self.walking_obs(ids)))[:, self.legs]
            actions[torch.from_numpy(ids)[:, None], torch.from_numpy(self.legs)[None, :]] = legs
        out = super().step(actions)
        done = np.flatnonzero(out[2].numpy())
        if len(done):
            self._new_episodes(done)
        return out
