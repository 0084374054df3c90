"""Residual PPO on one skill's subgoal (`sb-train task <t> --init-from <blender> --residual-on <skill>`).

A blender distilled from its script copies the script's hand-overs but not more. Fine-tuning the
whole blender with PPO moved those hand-overs and made it fall (docs/scripted-blenders.md).
Here the blender stays frozen (the *base*) and PPO trains only a small correction added to one
skill's subgoal, e.g. where reaching should aim so that the wrist ends on the target: FarReach's
wrists stop 1.5–2 cm short of their targets in x. Measured there, it made the blender worse
(docs/scripted-blenders.md, "PPO on a distilled blender").

    blender outputs = base(obs) + [0 … 0 | residual(obs) on the skill's subgoal | 0 … 0]

PPO's actions are the residual alone (its exploration noise touches nothing else), its last layer
starts at zero (iteration 0 is the base exactly), and it reads the observation through the base's
frozen normaliser. The export folds the two networks into one wider MLP of the same depth
(block-diagonal hidden layers, the residual's output rows added into the skill's subgoal), so it
is an ordinary blender: `sb-eval`, the Rust inference and ONNX need nothing new.
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import torch
import torch.nn as nn
from rsl_rl.models import MLPModel

from .blend import subgoal_slice
from .export import load_policy
from .hierarchical import frozen_skills
from .rsl import BlendingEnv

CLASS_NAME = "skillblender.residual:ResidualBlenderModel"


class BaseBlender:
    """An exported blender as a frozen torch function: obs → [subgoals | weight logits]."""

    def __init__(self, policy_dir: Path):
        self.dir = Path(policy_dir)
        p = load_policy(self.dir)
        if "blend" not in p.meta:
            raise ValueError(f"{self.dir} is a {p.meta['env']} skill policy, not a blender")
        self.meta = p.meta
        self.mean, self.std, self.eps = torch.from_numpy(p.mean), torch.from_numpy(p.std), p.eps
        self.layers = [(torch.from_numpy(w), torch.from_numpy(b)) for w, b in zip(p.weights, p.biases)]
        self.skill_dirs = [str((self.dir / s["dir"]).resolve()) for s in p.meta["blend"]["skills"]]

    def normalize(self, obs: torch.Tensor) -> torch.Tensor:
        return (obs - self.mean) / (self.std + self.eps)

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        x = self.normalize(obs)
        for i, (w, b) in enumerate(self.layers):
            x = nn.functional.linear(x, w, b)
            if i < len(self.layers) - 1:
                x = nn.functional.elu(x)
        return x

    def subgoal_slice(self, skill: str) -> slice:
        """Where `skill`'s subgoal sits in the blender's output."""
        try:
            return subgoal_slice([(s["name"], s["goal_dim"]) for s in self.meta["blend"]["skills"]], skill)
        except ValueError as e:
            raise ValueError(f"{self.dir}: {e}") from None


class ResidualBlenderModel(MLPModel):
    """rsl-rl actor: a small MLP whose output is the correction to one skill's subgoal."""

    def __init__(self, obs, obs_groups, obs_set, output_dim_: int, hidden_dims=(128, 128, 64), activation="elu",
                 obs_normalization=False, distribution_cfg=None, base: str = "", residual_skill: str = "",
                 **_blender_settings):
        # The base's normaliser, frozen, instead of one of its own: the fold into one MLP needs
        # both halves to read the same normalised observation.
        super().__init__(obs, obs_groups, obs_set, output_dim_, hidden_dims, activation, False, distribution_cfg)
        self.base = BaseBlender(Path(base))
        self.slice = self.base.subgoal_slice(residual_skill)
        if self.slice.stop - self.slice.start != output_dim_:
            raise ValueError(f"{residual_skill}'s subgoal has {self.slice.stop - self.slice.start} values, "
                             f"the env takes {output_dim_} residual actions")
        if len(self.base.layers) != len(hidden_dims) + 1:
            raise ValueError(f"the residual needs as many layers as the base ({len(self.base.layers) - 1} hidden) "
                             "to fold into one MLP")
        self.register_buffer("norm_mean", self.base.mean.clone())
        self.register_buffer("norm_scale", self.base.std + self.base.eps)
        last = [m for m in self.mlp if isinstance(m, nn.Linear)][-1]
        with torch.no_grad():  # iteration 0 is the base blender exactly
            last.weight.zero_()
            last.bias.zero_()

    def get_latent(self, obs, masks=None, hidden_state=None):
        x = torch.cat([obs[g] for g in self.obs_groups], dim=-1)
        return (x - self.norm_mean) / self.norm_scale

    def export_view(self):
        """The base and the residual folded into one blender MLP, shaped as `export_actor` reads
        an actor: equal outputs for every observation (pinned by tests/test_residual.py)."""
        base = self.base
        ours = [m for m in self.mlp if isinstance(m, nn.Linear)]
        merged = []
        with torch.no_grad():
            for i, ((wb, bb), layer) in enumerate(zip(base.layers, ours)):
                wr, br = layer.weight.detach(), layer.bias.detach()
                if i == 0:  # both read the normalised observation
                    w, b = torch.cat([wb, wr]), torch.cat([bb, br])
                elif i < len(ours) - 1:  # block-diagonal: each half sees only its own features
                    w = torch.block_diag(wb, wr)
                    b = torch.cat([bb, br])
                else:  # the residual's outputs land on the skill's subgoal
                    wz = torch.zeros(wb.shape[0], wr.shape[1])
                    wz[self.slice] = wr
                    w = torch.cat([wb, wz], dim=1)
                    b = bb.clone()
                    b[self.slice] += br
                lin = nn.Linear(w.shape[1], w.shape[0])
                lin.weight.copy_(w)
                lin.bias.copy_(b)
                merged.append(lin)
        frozen = frozen_skills(base.skill_dirs)
        blend = base.meta["blend"]
        return SimpleNamespace(
            obs_normalizer=SimpleNamespace(_mean=base.mean, _std=base.std, eps=base.eps),
            mlp=merged, frozen=frozen, blend_skills=[f.as_blend_skill() for f in frozen],
            per_joint=blend["weighting"] == "per_joint", task_goal_dim=blend["task_goal_dim"],
            num_joints=blend["num_joints"])


class ResidualBlendingEnv(BlendingEnv):
    """A task env whose actions are the residual on one skill's subgoal: each step adds it to the
    frozen base blender's outputs and blends the skills with them."""

    def __init__(self, env, base: str, residual_skill: str, teacher=None):
        self.base = BaseBlender(Path(base))
        super().__init__(env, self.base.skill_dirs, self.base.meta["blend"]["task_goal_dim"],
                         self.base.meta["blend"]["weighting"] == "per_joint", teacher)
        self.slice = self.base.subgoal_slice(residual_skill)
        self.num_actions = self.slice.stop - self.slice.start

    def step(self, actions: torch.Tensor):
        with torch.no_grad():
            out = self.base(torch.from_numpy(self.env.obs))  # read before the step overwrites it
            out[:, self.slice] += actions.detach()
        return super().step(out)
