"""Blending frozen skills (docs/reference.md §4.3): the one Python definition, used by training (torch,
differentiable) and by numpy callers; Rust mirrors it (crates/sb-blend/src/blend.rs; parity pinned
by crates/sb-blend/tests/blend.rs).

The blender's output for K skills is laid out as
    [subgoal_0 | subgoal_1 | … | logits]
with the logits skill-major: per-joint weighting has K × J of them ([skill0 joints…, skill1 …]),
scalar weighting K (one weight per skill, broadcast to every joint). Per step:
    W      = softmax over skills of the logits (independently per joint)
    g_i    = clip(subgoal_i, low_i, high_i)
    obs_i  = [g_i | the last (obs_dim_i − goal_dim_i) values of the task observation]
    a      = Σ_i W_i ⊙ π_i(obs_i)
A task observation is [task goal | clock | proprio]; a skill's tail is [proprio] or, for walking
(trained with the gait clock), [clock | proprio], so each skill sees exactly its training layout.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class Skill:
    policy: Callable
    goal_dim: int
    low: float
    high: float
    # Input width of the skill policy; None: the subgoal plus everything after the task goal.
    obs_dim: int | None = None


def output_dim(skills: Sequence[Skill], num_joints: int, per_joint: bool = True) -> int:
    return sum(s.goal_dim for s in skills) + len(skills) * (num_joints if per_joint else 1)


def shared_logit_basis(n_goal: int, num_skills: int, num_joints: int) -> np.ndarray:
    """The fixed linear map M from a network output [subgoals | K shared logits | K × J offsets] to a
    per-joint blender output [subgoals | K × J logits]: logitᵢⱼ = sharedᵢ + offsetᵢⱼ (float32,
    (n_goal + K·J) × (n_goal + K + K·J)).

    Why: with PPO's noise on 38 independent per-joint logits, every sample blends each joint its own
    way; with a shared logit per skill the noise moves the whole body from one skill towards the
    other, as scalar weights do, and the offsets (smaller noise) refine it per joint. M is folded
    into the last layer at export, so the exported blender is a plain per-joint one."""
    k, j = num_skills, num_joints
    m = np.zeros((n_goal + k * j, n_goal + k + k * j), np.float32)
    m[:n_goal, :n_goal] = np.eye(n_goal)
    for i in range(k):
        m[n_goal + i * j : n_goal + (i + 1) * j, n_goal + i] = 1.0
    m[n_goal:, n_goal + k :] = np.eye(k * j)
    return m


def output_from(subgoals: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The blender output ([subgoals | logits], float32) whose softmax gives back `weights` (B × K × J):
    a script's subgoals and weights as a network's, to blend or to change before blending."""
    logits = np.log(np.clip(weights, 1e-12, 1.0)).reshape(len(weights), -1)
    return np.concatenate([subgoals, logits], axis=1).astype(np.float32)


def subgoal_slice(skills: Sequence[tuple[str, int]], skill: str) -> slice:
    """Where `skill`'s subgoal sits in a blender's output, from its skills' (name, goal_dim) in order."""
    at = 0
    for name, goal_dim in skills:
        if name == skill:
            return slice(at, at + goal_dim)
        at += goal_dim
    raise ValueError(f"the blender blends {', '.join(n for n, _ in skills)}, not {skill}")


def gate_dim(skills: Sequence[tuple[str, int]], gate: dict | None) -> int:
    """Network outputs a gate adds past the blender's, for its skills' (name, goal_dim) in order:
    `modes` candidates of the gated skill's subgoal width, then `modes` logits (0 without a gate)."""
    if not gate:
        return 0
    at = subgoal_slice(skills, gate["skill"])
    if gate["modes"] < 2:
        raise ValueError(f"a gate needs at least 2 modes, got {gate['modes']}")
    return gate["modes"] * (at.stop - at.start + 1)


def apply_gate(net_out, skills: Sequence[tuple[str, int]], gate: dict | None):
    """The blender output from a gated network's (torch): the gated skill's subgoal is its plain
    block plus Σₘ softmax(ℓ)ₘ cₘ, the network's output being [blender output | c₀ … c_{M−1} | ℓ]
    (`blend.gate` in policy.json; Rust: crates/sb-blend/src/gate.rs). Returns (blender output,
    the gate's logits, or None without a gate)."""
    import torch

    if not gate:
        return net_out, None
    n = net_out.shape[1] - gate_dim(skills, gate)  # the blender output's width
    at = subgoal_slice(skills, gate["skill"])
    m, g = gate["modes"], at.stop - at.start
    candidates = net_out[:, n : n + m * g].reshape(-1, m, g)
    logits = net_out[:, n + m * g : n + m * (g + 1)]
    mixed = net_out[:, at] + (torch.softmax(logits, dim=1)[:, :, None] * candidates).sum(1)
    return torch.cat([net_out[:, : at.start], mixed, net_out[:, at.stop : n]], dim=1), logits


def blend_torch(out, task_obs, task_goal_dim: int, skills: Sequence[Skill], num_joints: int, per_joint: bool = True):
    """Torch tensors in and out (gradients flow through the frozen skills into `out`).
    Returns (actions [B, J], weights [B, K, J], clamped subgoals [B, Σ goal_dim])."""
    import torch

    k = len(skills)
    if out.shape[-1] != output_dim(skills, num_joints, per_joint):
        raise ValueError(
            f"blender output has {out.shape[-1]} values, expected {output_dim(skills, num_joints, per_joint)}"
        )
    n_goal = sum(s.goal_dim for s in skills)
    logits = out[:, n_goal:].reshape(-1, k, num_joints if per_joint else 1)  # -1: batch-size free (ONNX)
    w = torch.softmax(logits, dim=1).expand(-1, k, num_joints)
    actions, goals, at = 0.0, [], 0
    for i, s in enumerate(skills):
        g = out[:, at : at + s.goal_dim].clamp(s.low, s.high)
        at += s.goal_dim
        goals.append(g)
        tail = task_obs.shape[1] - task_goal_dim if s.obs_dim is None else s.obs_dim - s.goal_dim
        if tail > task_obs.shape[1] - task_goal_dim:
            raise ValueError(
                f"skill {i} needs {tail} shared observations, the task has {task_obs.shape[1] - task_goal_dim}"
            )
        actions = actions + w[:, i] * s.policy(torch.cat([g, task_obs[:, task_obs.shape[1] - tail :]], dim=1))
    return actions, w, torch.cat(goals, dim=1)


def blend(
    out: np.ndarray,
    task_obs: np.ndarray,
    task_goal_dim: int,
    skills: Sequence[Skill],
    num_joints: int,
    per_joint: bool = True,
):
    """numpy in and out (skill policies take and return numpy): `blend_torch` without gradients."""
    import torch

    def numpy_skill(s: Skill) -> Skill:
        return Skill(
            lambda x: torch.from_numpy(np.asarray(s.policy(x.numpy()), np.float32)),
            s.goal_dim,
            s.low,
            s.high,
            s.obs_dim,
        )

    with torch.no_grad():
        a, w, g = blend_torch(
            torch.from_numpy(np.asarray(out, np.float32)),
            torch.from_numpy(np.asarray(task_obs, np.float32)),
            task_goal_dim,
            [numpy_skill(s) for s in skills],
            num_joints,
            per_joint,
        )
    return a.numpy(), np.ascontiguousarray(w.numpy()), g.numpy()
