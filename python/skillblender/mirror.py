"""A task env seen through a mirror, for blenders that run some episodes as their mirror image.

The robot and BoxPush's scene are left–right symmetric; the reaching skill is not: it pushes with
its left hand far better than with its right. A blender with the mirror `left_pushes` sees every
push to the left as the mirror image of a push to the right, and its joint actions are mirrored
back (crates/sb-blend/src/mirror.rs holds the mirror and the rule: each episode decides at its
first step and keeps the decision). Training wraps the task env in `MirroredEpisodes`, so that the
blender network, the frozen skills and a script teacher all see the mirrored world; the export
writes `blend.mirror` into policy.json and `sb-eval`'s Rust inference applies the same mirror.

    env = MirroredEpisodes(skillblender.make("box_push", 64), "left_pushes")
    obs, _ = env.reset()          # a push to the left reads as one to the right
    env.step(actions)             # actions in the mirrored world; the robot gets their mirror image
"""
from __future__ import annotations

import numpy as np

from . import _native
from .env import EnvWrapper, VecEnv


class MirroredEpisodes(EnvWrapper):
    """A `VecEnv` whose mirrored episodes (per `rule`) observe and act in the mirror. `obs` is this
    wrapper's own buffer, overwritten by every `reset()` and `step()` (the env's aliasing rule);
    `privileged_obs`, rewards and dones are the env's, unmirrored (the critic sees the world)."""

    def __init__(self, env: VecEnv, rule: str):
        super().__init__(env)
        self.mirror = _native.EpisodeMirror(env.name, rule)
        self.mirror_rule = rule
        self.obs = np.zeros_like(env.obs)
        self._see()

    def _see(self) -> None:
        self.obs[:] = self.mirror.observe(self.env.obs)

    @property
    def mirrored(self) -> np.ndarray:
        """Per env: its episode runs in the mirror."""
        return np.array(self.mirror.mirrored, dtype=bool)

    def reset(self):
        self.env.reset()
        self._see()
        return self.obs, self.env.privileged_obs

    def step(self, actions):
        world = self.mirror.restore(self.env._check_actions(actions))
        _, privileged, rewards, dones, info = self.env.step(world)
        self._see()
        return self.obs, privileged, rewards, dones, info

    def __repr__(self) -> str:
        return f"MirroredEpisodes({self.env!r}, {self.mirror_rule!r})"
