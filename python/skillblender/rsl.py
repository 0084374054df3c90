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
        groups = {
            "policy": torch.from_numpy(self.env.obs.copy()),
            "critic": torch.from_numpy(self.env.privileged_obs.copy()),
        }
        return TensorDict(groups, batch_size=[self.num_envs])

    def get_observations(self) -> TensorDict:
        return self._obs()

    def step(self, actions: torch.Tensor):
        _, _, rewards, dones, info = self.env.step(actions.detach().cpu().numpy())
        extras = {
            "time_outs": torch.from_numpy(info["time_outs"].copy()),
            "log": {f"reward/{k}": v for k, v in info["rewards"].items()},
        }
        return self._obs(), torch.from_numpy(rewards.copy()), torch.from_numpy(dones.copy()), extras


class BlendingEnv(RslRlEnv):
    """A task env whose actions are a blender's outputs ([subgoals | weight logits]): each step
    blends the frozen skills' actions in Rust (`_native.SkillBlend`, no gradients needed: PPO's
    noise is on the blender's outputs) and steps the task env with them. For `BlenderOutputModel`.

    `hold` > 1 makes the high level act every `hold` control steps (a semi-MDP): its output is
    held while the skills run closed-loop on fresh observations, and PPO sees one transition with
    the rewards summed over the held steps (an env whose episode ends inside them stops adding
    rewards then; its next observation is the new episode's). Why: one decision per 0.1-0.2 s
    lets GAE credit the seconds a reach takes, and per-step noise on the outputs is otherwise
    low-passed away by the closed-loop skills underneath."""

    def __init__(
        self,
        env: VecEnv,
        skills: list[str],
        task_goal_dim: int,
        per_joint: bool = True,
        hold: int = 1,
        shared_logits: bool = False,
        posture: dict | None = None,
    ):
        from . import _native
        from .blend import shared_logit_basis

        if hold < 1:
            raise ValueError(f"hold must be ≥ 1 control step, got {hold}")
        super().__init__(env)
        weighting = "per_joint" if per_joint else "scalar"
        pose = tuple(list(posture[k]) for k in ("joints", "low", "high")) if posture else None
        self.blend = _native.SkillBlend([str(s) for s in skills], task_goal_dim, weighting, pose)
        self.task_goal_dim, self.per_joint, self.num_joints = task_goal_dim, per_joint, env.num_actions
        self.num_actions = self.blend.output_dim
        self.basis = None  # PPO's actions → blender outputs (BlenderOutputModel's shared_logits)
        if shared_logits:
            k = len(skills)
            self.basis = shared_logit_basis(self.num_actions - k * self.num_joints, k, self.num_joints).T.copy()
            self.num_actions += k
        self.hold = hold

    def blended(self, outputs: np.ndarray) -> np.ndarray:
        """Joint actions for PPO's actions, on the env's current observations."""
        if self.basis is not None:
            outputs = np.ascontiguousarray(outputs @ self.basis)
        return self.blend.compose(outputs, self.env.obs)

    def step(self, actions: torch.Tensor):
        out = np.ascontiguousarray(actions.detach().cpu().numpy(), dtype=np.float32)
        if self.hold == 1:
            return RslRlEnv.step(self, torch.from_numpy(self.blended(out)))
        total = np.zeros(self.num_envs, np.float32)
        done = np.zeros(self.num_envs, bool)
        time_out = np.zeros(self.num_envs, bool)
        terms: dict[str, float] = {}
        for _ in range(self.hold):
            _, _, rewards, dones, info = self.env.step(self.blended(out))
            live = ~done
            total[live] += rewards[live]
            time_out |= live & (info["time_outs"] > 0)
            done |= dones > 0
            for k, v in info["rewards"].items():
                terms[k] = terms.get(k, 0.0) + v / self.hold
        extras = {
            "time_outs": torch.from_numpy(time_out.astype(np.float32)),
            "log": {f"reward/{k}": v for k, v in terms.items()},
        }
        return self._obs(), torch.from_numpy(total), torch.from_numpy(done.astype(np.float32)), extras
