"""Blending frozen skills (reference spec §4.3), the one Python definition that Rust mirrors
(crates/sb-blend/src/blend.rs; parity pinned by crates/sb-blend/tests/blend.rs).

The blender's output for K skills is laid out as
    [subgoal_0 | subgoal_1 | … | logits]
with the logits skill-major: per-joint weighting has K × J of them ([skill0 joints…, skill1 …]),
scalar weighting K (one weight per skill, broadcast to every joint). Per step:
    W      = softmax over skills of the logits (independently per joint)
    g_i    = clip(subgoal_i, low_i, high_i)
    obs_i  = [g_i | task_obs[task_goal_dim:]]      (the shared proprioceptive block)
    a      = Σ_i W_i ⊙ π_i(obs_i)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

# Subgoal clamp per skill (official `low_high`).
SKILL_CLAMP = {"h1_walking": (-2.0, 2.0), "h1_reaching": (-1.0, 1.0),
               "h1_squatting": (-1.0, 1.0), "h1_stepping": (-1.0, 1.0)}


@dataclass
class Skill:
    policy: Callable[[np.ndarray], np.ndarray]
    goal_dim: int
    low: float
    high: float


def output_dim(skills: Sequence[Skill], num_joints: int, per_joint: bool = True) -> int:
    return sum(s.goal_dim for s in skills) + len(skills) * (num_joints if per_joint else 1)


def blend(out: np.ndarray, task_obs: np.ndarray, task_goal_dim: int, skills: Sequence[Skill],
          num_joints: int, per_joint: bool = True):
    """Returns (actions [B, J], weights [B, K, J], clamped subgoals [B, Σ goal_dim])."""
    out = np.asarray(out, np.float32)
    task_obs = np.asarray(task_obs, np.float32)
    k = len(skills)
    if out.shape[-1] != output_dim(skills, num_joints, per_joint):
        raise ValueError(f"blender output has {out.shape[-1]} values, expected {output_dim(skills, num_joints, per_joint)}")
    n_goal = sum(s.goal_dim for s in skills)
    logits = out[:, n_goal:].reshape(len(out), k, num_joints if per_joint else 1)
    logits = logits - logits.max(axis=1, keepdims=True)
    w = np.exp(logits)
    w = w / w.sum(axis=1, keepdims=True)
    w = np.broadcast_to(w, (len(out), k, num_joints)).astype(np.float32)
    proprio = task_obs[:, task_goal_dim:]
    actions = np.zeros((len(out), num_joints), np.float32)
    goals, at = [], 0
    for i, s in enumerate(skills):
        g = np.clip(out[:, at:at + s.goal_dim], s.low, s.high)
        at += s.goal_dim
        goals.append(g)
        actions += w[:, i] * s.policy(np.concatenate([g, proprio], axis=1))
    return actions, np.ascontiguousarray(w), np.concatenate(goals, axis=1)
