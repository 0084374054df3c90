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
    def world_obs(self) -> np.ndarray:
        """The env's own observation, unmirrored (the script's input: `script_labels`)."""
        return self.env.obs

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


def script_labels(script, env):
    """A task script's (actions, weights, subgoals) for `env`'s current state, in the frame a
    blender trained on `env` acts in: the mirrored frame for an episode `env` runs in the mirror.
    An exported blender with the same mirror (`_native.BlendedPolicy`) is called the same way.

    The script (`_native.ScriptedBlender`) keeps per-episode state and tells an episode's first
    step by the gait clock reading (0, 1); a mirrored observation's clock reads half a cycle on
    there. So the script is given the world's observation and runs its own mirror (BoxPush's
    rule is the env's, `left_pushes`), and hands back what it output in the frame it saw. Given the
    mirrored observation instead, the script never sees a mirrored episode start, and labels it
    with no side-step and the push aimed as for the row's previous episode."""
    if getattr(env, "mirror_rule", None) is None:
        return script.act(np.ascontiguousarray(env.obs[:, : script.obs_dim]))
    if env.mirror_rule != "left_pushes":
        raise ValueError(f"the script runs the mirror left_pushes, the env {env.mirror_rule}")
    return script.act(np.ascontiguousarray(env.world_obs), frame="seen")
