"""PPO anchored to the task's scripted blender (`sb-eval --policy scripted`).

A blender distilled from its script (`python -m skillblender.distill`) matches the script but
cannot beat it, and plain PPO from there first unlearns the script's hand-over (the weights'
switch from walking to reaching that the script times to the robot standing still:
docs/scripted-blenders.md, "PPO on a distilled blender"). `PPOWithTeacher` keeps the script in the loop: the env
labels every state of the rollout with what the script would output there (its per-joint weights
and subgoals, `RslRlEnv(teacher=...)`), and after each PPO update the blender takes supervised steps
towards those labels with weight `teacher_coef`, the imitation loss of the distillation. PPO is
then free to improve on the script where the reward says so, at a cost that grows with the
distance from it. The actor's observation normaliser keeps the statistics it starts with
(`algorithm.teacher_keep_normalizer`, default true): refining them with the rollouts while the
critic warmed up (weights untouched) took the distilled far_reach blender from 0.0331 / 0.0258 m
to 0.0370 / 0.0321 m on seeds 1 / 2.

    sb-train task far_reach --out runs/far_reach_t --init-from runs/bc/far_reach/policy \\
        --skills-dir checkpoints/candidates --critic-warmup 100 --teacher 1.0
"""
from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.algorithms import PPO

CLASS_NAME = "skillblender.teacher:PPOWithTeacher"
# Observation group of the script's labels: [per-joint weights (skills × joints) | subgoals].
LABELS = "teacher"


def imitation_loss(actor, raw_obs: torch.Tensor, weights: torch.Tensor, subgoals: torch.Tensor,
                   modes: torch.Tensor | None = None):
    """(cross entropy of the blender's per-joint softmax against the script's weights, squared error
    of its subgoals against the script's, clamped to the skills' subgoal ranges, cross entropy of
    its gate against the script's modes: zero without a gate or modes)."""
    from .hierarchical import blender_output

    skills = actor.blend_skills
    n_goal = sum(s.goal_dim for s in skills)
    low, high = subgoal_bounds(skills)
    out, gate_logits = blender_output(actor, actor.mlp(actor.obs_normalizer(raw_obs)))
    logp = torch.log_softmax(out[:, n_goal:].reshape(-1, len(skills), weights.shape[-1]), dim=1)
    ce = -(weights * logp).sum(1).mean()
    mse = ((out[:, :n_goal] - subgoals.clamp(low, high)) ** 2).mean()
    gate = torch.zeros(()) if gate_logits is None or modes is None else \
        nn.functional.cross_entropy(gate_logits, modes.long())
    return ce, mse, gate


def subgoal_bounds(skills) -> tuple[torch.Tensor, torch.Tensor]:
    """The skills' subgoal clamps, one value per subgoal entry: (low, high)."""
    return (torch.cat([torch.full((s.goal_dim,), s.low) for s in skills]),
            torch.cat([torch.full((s.goal_dim,), s.high) for s in skills]))


def split_labels(labels: torch.Tensor, num_skills: int, num_joints: int):
    """The label group as (weights [B, skills, joints], subgoals [B, Σ goal widths])."""
    k = num_skills * num_joints
    return labels[:, :k].reshape(-1, num_skills, num_joints), labels[:, k:]


def uses_teacher(cfg: dict) -> bool:
    return cfg["algorithm"].get("class_name") == CLASS_NAME


class PPOWithTeacher(PPO):
    """rsl-rl's PPO plus, after every update, `num_mini_batches` supervised steps over the rollout
    towards the script's labels (observation group "teacher"), weighted by `teacher_coef`."""

    def __init__(self, actor, critic, storage, teacher_coef: float = 1.0, teacher_keep_normalizer: bool = True,
                 **kwargs):
        if not teacher_coef >= 0.0:
            raise ValueError(f"teacher_coef must be ≥ 0, got {teacher_coef}")
        super().__init__(actor, critic, storage, **kwargs)
        self.teacher_coef = float(teacher_coef)
        self.keep_normalizer = bool(teacher_keep_normalizer)

    def update(self) -> dict[str, float]:
        norm = getattr(self.actor, "obs_normalizer", None)
        if self.keep_normalizer and getattr(norm, "until", 0) is None and float(norm.count) > 0:
            # The actor's observation statistics stay those it starts with (--init-from: the
            # distilled blender's): the network is a function of them, and refining them with
            # PPO's rollouts alone made the distilled far_reach blender worse (teacher.py docs).
            norm.until = int(norm.count)
        losses = super().update()
        # A frozen actor (sb-train's --critic-warmup) learns nothing, from PPO or from the script.
        if self.teacher_coef > 0.0 and any(p.requires_grad for p in self.actor.mlp.parameters()):
            losses["teacher_ce"], losses["teacher_mse"] = self._imitate()
        return losses

    def _imitate(self) -> tuple[float, float]:
        obs = self.storage.observations.flatten(0, 1)
        if LABELS not in obs.keys():
            raise RuntimeError("PPOWithTeacher needs the env's script labels (RslRlEnv(teacher=...))")
        raw = torch.cat([obs[g] for g in self.actor.obs_groups], dim=-1)
        weights, subgoals = split_labels(obs[LABELS], len(self.actor.blend_skills), self.actor.num_joints)
        perm = torch.randperm(raw.shape[0])
        size = max(1, raw.shape[0] // self.num_mini_batches)
        sums = [0.0, 0.0]
        for i in range(self.num_mini_batches):
            idx = perm[i * size:(i + 1) * size]
            ce, mse, _ = imitation_loss(self.actor, raw[idx], weights[idx], subgoals[idx])
            self.optimizer.zero_grad()
            (self.teacher_coef * (ce + mse)).backward()
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
            self.optimizer.step()
            sums[0] += ce.item()
            sums[1] += mse.item()
        return sums[0] / self.num_mini_batches, sums[1] / self.num_mini_batches
