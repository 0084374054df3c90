"""Left-right mirror of the walking and reaching skills' observations and actions, for rsl-rl's
symmetry extension (Mittal et al., ICRA 2024): `--symmetry` adds its mirror loss, which asks the
policy to answer a mirrored observation with the mirrored action, so it learns both sides of a gait
(or both hands) from either (configs.SYMMETRY; data augmentation is the extension's other mode).

    sb-train skill h1_walking ... --symmetry
    sb-train skill h1_reaching ... --symmetry

Why: a walking policy trained without it learned to turn left only (+0.32 rad/s at ωz = +1, none
at −1, although the robot and the command distribution are symmetric): it found one side of the
turning gait first and never the other. Reaching policies trained without it push BoxPush's cube
well with one hand and badly with the other, a different hand for different runs
(docs/scripted-blenders.md, "box_push: known failure modes").

Reaching's goal block (wrist − target per hand, heading frame) mirrors as the two hands swap and
y flips; it has no gait clock. Its critic's raw goal holds world-frame targets, mirrored as if the
robot faced +x, like the push velocities (critic-only; the mirror loss reads the actor's half).

The mirror is the reflection about the robot's sagittal (x–z) plane: left and right joints swap,
the joints that rotate about x or z (hip yaw and roll, torso, shoulder roll and yaw) change sign;
body-frame vectors v → (vx, −vy, vz), angular ω → (−ωx, ωy, −ωz), roll and yaw change sign; the
command (vx, vy, ωz) → (vx, −vy, −ωz); the gait phase moves half a cycle (the other foot swings),
so (sin, cos) → (−sin, −cos) and the stance flags swap. The world-frame push velocities are
mirrored as if the robot faced +x (they are critic-only and small). Layouts: the actor's is
`VecEnv.obs_layout`; the critic frame's is `privileged_frame_dim` in crates/sb-sim/src/envs/env.rs,
pinned by tests/test_symmetry.py.
"""

from __future__ import annotations

import torch

from skillblender._native import H1_MIRROR_PERM, H1_MIRROR_SIGN

# Joint order (sb_sim::h1::JOINT_NAMES): left leg 0–4, right leg 5–9, torso 10, left arm 11–14,
# right arm 15–18. Mirror: swap sides; flip hip yaw/roll, torso, shoulder roll/yaw. The map is
# Rust's (sb_sim::h1::MIRROR_PERM / MIRROR_SIGN), which BoxPush's scripted blender uses too.
JOINT_PERM = list(H1_MIRROR_PERM)
JOINT_SIGN = list(H1_MIRROR_SIGN)

NUM_JOINTS = 19
COMMAND_SIGN = [1.0, -1.0, -1.0]  # (vx, vy, ωz), also their scaled goal block
LIN_SIGN = [1.0, -1.0, 1.0]
ANG_SIGN = [-1.0, 1.0, -1.0]
RPY_SIGN = [-1.0, 1.0, -1.0]
PUSH_SIGN = [1.0, -1.0, -1.0, 1.0, -1.0]  # world (vx, vy, ωx, ωy, ωz)


def _joints(x: torch.Tensor) -> torch.Tensor:
    return x[:, JOINT_PERM] * x.new_tensor(JOINT_SIGN)


def _signs(x: torch.Tensor, signs) -> torch.Tensor:
    return x * x.new_tensor(signs)


def _actor_proprio(obs: torch.Tensor, at: int, skill: str) -> list[torch.Tensor]:
    """The actor's [q 19 | q̇ 19 | last action 19 | ω 3 | rpy 3] from column `at` to the end."""
    n = NUM_JOINTS
    parts = [_joints(obs[:, at + k * n : at + (k + 1) * n]) for k in range(3)]
    at += 3 * n
    assert at + 6 == obs.shape[1], f"not the {skill} actor layout"
    return parts + [_signs(obs[:, at : at + 3], ANG_SIGN), _signs(obs[:, at + 3 : at + 6], RPY_SIGN)]


def _critic_body(f: torch.Tensor, at: int) -> tuple[list[torch.Tensor], int]:
    """A critic frame's [q−q₀ 19 | 0.05·q̇ 19 | actions 19 | base z | 2·v 3 | ω 3 | rpy 3 | push 5 |
    friction | added mass | foot contacts 2] from column `at`, and the column after it."""
    n = NUM_JOINTS
    out = [_joints(f[:, at + k * n : at + (k + 1) * n]) for k in range(3)]
    at += 3 * n
    out.append(f[:, at : at + 1])  # base height
    out.append(_signs(f[:, at + 1 : at + 4], LIN_SIGN))
    out.append(_signs(f[:, at + 4 : at + 7], ANG_SIGN))
    out.append(_signs(f[:, at + 7 : at + 10], RPY_SIGN))
    out.append(_signs(f[:, at + 10 : at + 15], PUSH_SIGN))
    out.append(f[:, at + 15 : at + 17])  # friction, added mass
    out.append(f[:, [at + 18, at + 17]])  # foot contacts swap
    return out, at + 19


def _per_frame(obs: torch.Tensor, frame_dim: int, mirror_frame, skill: str) -> torch.Tensor:
    frames = obs.shape[1] // frame_dim
    assert frames * frame_dim == obs.shape[1], f"not the {skill} critic layout"
    return torch.cat([mirror_frame(obs[:, k * frame_dim : (k + 1) * frame_dim]) for k in range(frames)], dim=1)


def mirror_actor_obs(obs: torch.Tensor) -> torch.Tensor:
    """Actor observation [goal 3 | clock 2 | q 19 | q̇ 19 | last action 19 | ω 3 | rpy 3]."""
    head = [_signs(obs[:, 0:3], COMMAND_SIGN), -obs[:, 3:5]]
    return torch.cat(head + _actor_proprio(obs, 5, "walking"), dim=1)


CRITIC_FRAME = 105  # privileged_frame_dim(h1_walking)


def _mirror_critic_frame(f: torch.Tensor) -> torch.Tensor:
    """[raw goal 3 | goal obs 3 | body (`_critic_body`) | gait sin, cos | stance 2 | q − q_ref 19]."""
    out, at = _critic_body(f, 6)
    out = [_signs(f[:, 0:3], COMMAND_SIGN), _signs(f[:, 3:6], COMMAND_SIGN)] + out
    out.append(-f[:, at : at + 2])  # gait phase + half a cycle
    out.append(f[:, [at + 3, at + 2]])  # stance swap
    out.append(_joints(f[:, at + 4 : at + 4 + NUM_JOINTS]))
    assert at + 4 + NUM_JOINTS == CRITIC_FRAME, "not the walking critic layout"
    return torch.cat(out, dim=1)


def mirror_critic_obs(obs: torch.Tensor) -> torch.Tensor:
    return _per_frame(obs, CRITIC_FRAME, _mirror_critic_frame, "walking")


def _augment(mirrors: dict, obs, actions):
    out_obs = out_actions = None
    if obs is not None:
        out_obs = type(obs)(
            {k: torch.cat([obs[k], mirrors[k](obs[k])], dim=0) for k in obs.keys()}, batch_size=[2 * obs.batch_size[0]]
        )
    if actions is not None:
        out_actions = torch.cat([actions, _joints(actions)], dim=0)
    return out_obs, out_actions


def mirror_walking(env=None, obs=None, actions=None):
    """rsl-rl's `data_augmentation_func`: the batch followed by its mirror image."""
    return _augment(MIRRORS, obs, actions)


MIRRORS = {"policy": mirror_actor_obs, "critic": mirror_critic_obs}


# Reaching: [goal 6 = wrist − target, left then right (heading frame) | q 19 | q̇ 19 | last action 19
# | ω 3 | rpy 3]; the critic frame [raw targets 6 | goal obs 6 | q−q₀ | 0.05·q̇ | actions | base z |
# 2·v 3 | ω 3 | rpy 3 | push 5 | friction | added mass | foot contacts 2] (privileged_frame_dim).
REACHING_CRITIC_FRAME = 88


def _hands(x: torch.Tensor) -> torch.Tensor:
    """Two points (left, right): swapped, y flipped."""
    return torch.cat([_signs(x[:, 3:6], LIN_SIGN), _signs(x[:, 0:3], LIN_SIGN)], dim=1)


def mirror_reaching_actor_obs(obs: torch.Tensor) -> torch.Tensor:
    return torch.cat([_hands(obs[:, 0:6])] + _actor_proprio(obs, 6, "reaching"), dim=1)


def _mirror_reaching_critic_frame(f: torch.Tensor) -> torch.Tensor:
    out, at = _critic_body(f, 12)
    assert at == REACHING_CRITIC_FRAME, "not the reaching critic layout"
    return torch.cat([_hands(f[:, 0:6]), _hands(f[:, 6:12])] + out, dim=1)


def mirror_reaching_critic_obs(obs: torch.Tensor) -> torch.Tensor:
    return _per_frame(obs, REACHING_CRITIC_FRAME, _mirror_reaching_critic_frame, "reaching")


REACHING_MIRRORS = {"policy": mirror_reaching_actor_obs, "critic": mirror_reaching_critic_obs}


def mirror_reaching(env=None, obs=None, actions=None):
    """rsl-rl's `data_augmentation_func` for reaching: the batch followed by its mirror image."""
    return _augment(REACHING_MIRRORS, obs, actions)
