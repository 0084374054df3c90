"""Training a skill inside a task, driven by the task's scripted blender or a learned one.

`sb-train skill h1_reaching --in-task box_push --task-skills D --init-from D/h1_reaching`: every
episode is a BoxPush episode, and the task's script (`sb-eval --policy scripted`, the Rust
`ScriptedBlender`) decides as it always does: per joint, how much of each skill acts, and each
skill's subgoal. The other skills are the frozen policies in D; the trained one is PPO's actor,
fed the observation the script's subgoal gives it (the same one it reads in the blend), and its
joint actions enter the blend where the frozen copy's would. The reward is the task's.

Why: every reaching trained past BoxPush's reaching (21,800), on reaching's own reward, pushed
worse under the script, with or without a load on the wrists (docs/scripted-blenders.md, "box_push:
known failure modes"): nothing in that reward sees a push. Here the skill is trained on what the push asks of it,
with the hand on the cube, the script's subgoals and the legs the script gives it.

For a task whose script runs some episodes in the mirror (BoxPush: `left_pushes`), the env is the
mirrored one (skillblender/mirror.py): the skills see, and act in, the frame the script saw. The
critic reads the skill's observation, the task's privileged observation (the world's), the
script's weights on the skill and the time into the episode. The skill's observation normaliser
is frozen (`sb-train` sets it so): it keeps the statistics the skill was trained with.
Episodes are not started at random lengths: the script tells an episode's start by its first step.

`--task-driver P` puts an exported blender in the script's place (its per-joint weights and
subgoals through sb-eval's Rust inference, in the mirror it runs): the skill is then trained for
the blender that will use it, not for the script the blender imitates
(assets/policies/box_push/MODEL_CARD.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from . import _native
from .configs import SCRIPT_MIRROR
from .hierarchical import frozen_skills
from .mirror import MirroredEpisodes, script_labels
from .rsl import RslRlEnv
from .run_folder import copy_policy


def task_env_for_script(env):
    """`env` (a task env) seen as its script sees it: mirrored where the script mirrors."""
    rule = SCRIPT_MIRROR.get(env.name)
    return MirroredEpisodes(env, rule) if rule else env


def driver_skills(task: str, policy_dir: str | Path) -> list[str]:
    """The skills an exported blender of `task` blends, in order, once it is checked to be one that
    can drive `task`'s in-task training: that task's, in the mirror the env runs (`SCRIPT_MIRROR`)."""
    path = Path(policy_dir) / "policy.json"
    try:
        meta = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise ValueError(f"cannot read the blender at {path}: {e}") from None
    blend = meta.get("blend")
    if not blend:
        raise ValueError(f"{policy_dir} is not a blender (no blend section in policy.json)")
    if meta.get("env") != task:
        raise ValueError(f"{policy_dir} blends for {meta.get('env')}, not {task}")
    if blend.get("mirror") != SCRIPT_MIRROR.get(task):
        raise ValueError(
            f"{policy_dir} runs the mirror {blend.get('mirror')}, {task}'s in-task env {SCRIPT_MIRROR.get(task)}"
        )
    return [s["name"] for s in blend["skills"]]


def check_driver(task: str, policy_dir: str | Path, script_skills: list[str]) -> None:
    """`driver_skills`, and the same skills in the same order as the task's script (`script_skills`):
    the frozen skills of the blend are looked up by the script's names."""
    names = driver_skills(task, policy_dir)
    if names != script_skills:
        raise ValueError(f"{policy_dir} blends {', '.join(names)}, the {task} script {', '.join(script_skills)}")


def copy_driver(src: Path, dst: Path) -> None:
    """Copies an exported blender and the skills it carries (what `_native.BlendedPolicy` loads)."""
    copy_policy(src, dst)
    for s in json.loads((src / "policy.json").read_text())["blend"]["skills"]:
        copy_policy(src / s["dir"], dst / s["dir"])


class SkillInTaskEnv(RslRlEnv):
    """A task env in which PPO's actions are one skill's joint actions inside the task's blend (the
    weights and subgoals of its script, or of the blender `driver`; the other skills frozen)."""

    def __init__(self, env, skill: str, skills_dir: str | Path, driver: str | Path | None = None):
        skills_dir = Path(skills_dir)
        self.driver = _native.ScriptedBlender(env.name, str(skills_dir))
        names = list(self.driver.skill_names)
        if driver is not None:
            check_driver(env.name, driver, names)
            self.driver = _native.BlendedPolicy(str(driver))
        if skill not in names:
            raise ValueError(f"the {env.name} script blends {', '.join(names)}, not {skill}")
        self.skills = [f.as_blend_skill() for f in frozen_skills([str(skills_dir / n) for n in names])]
        self.k = names.index(skill)
        self.task_goal_dim = env.obs_layout["goal"].stop
        shared = env.num_obs - self.task_goal_dim
        for n, s in zip(names, self.skills):
            if s.obs_dim - s.goal_dim > shared:
                raise ValueError(f"{n} reads {s.obs_dim - s.goal_dim} shared observations, {env.name} has {shared}")
        super().__init__(env)  # resets the env
        self._drive()

    # The script tells an episode's start by its first step: no random initial lengths.
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(self.env.episode_lengths.astype(np.int64))

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        pass

    def _drive(self) -> None:
        """The driver's weights and subgoals for the current state (called once per state, in
        order: it keeps each env's phase and memory), and every skill's observation from them."""
        _, w, g = script_labels(self.driver, self.env)
        self.weights = torch.from_numpy(np.ascontiguousarray(w))
        obs = torch.from_numpy(self.env.obs.copy())
        self.skill_obs, at = [], 0
        for s in self.skills:
            goal = torch.from_numpy(g[:, at : at + s.goal_dim]).clamp(s.low, s.high)
            at += s.goal_dim
            self.skill_obs.append(torch.cat([goal, obs[:, obs.shape[1] - (s.obs_dim - s.goal_dim) :]], dim=1))

    def _obs(self) -> TensorDict:
        policy = self.skill_obs[self.k].clone()
        # The time into the episode too: a task's episodes are short (BoxPush 2.5 s) and what reward
        # is left in one depends on it, which nothing else in the observation tells.
        time = torch.from_numpy(self.env.episode_lengths.astype(np.float32) / self.env.max_episode_length)
        critic = torch.cat(
            [policy, torch.from_numpy(self.env.privileged_obs.copy()), self.weights[:, self.k], time[:, None]], dim=1
        )
        return TensorDict({"policy": policy, "critic": critic}, batch_size=[self.num_envs])

    def blend(self, actions: torch.Tensor) -> torch.Tensor:
        """The joint actions: the driver's per-joint mix of the frozen skills, `actions` in place
        of the trained skill's."""
        with torch.no_grad():
            out = torch.zeros_like(actions)
            for i, s in enumerate(self.skills):
                a = actions if i == self.k else s.policy(self.skill_obs[i])
                out += self.weights[:, i] * a
        return out

    def step(self, actions: torch.Tensor):
        _, _, rewards, dones, info = self.env.step(np.ascontiguousarray(self.blend(actions.detach()).numpy()))
        self._drive()
        extras = {
            "time_outs": torch.from_numpy(info["time_outs"].copy()),
            "log": {f"reward/{k}": v for k, v in info["rewards"].items()},
        }
        return self._obs(), torch.from_numpy(rewards.copy()), torch.from_numpy(dones.copy()), extras
