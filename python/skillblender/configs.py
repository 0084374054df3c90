"""Training configuration of each skill, in one readable place.

PPO and network numbers follow the official configs (docs/reference.md §2, §4.4) except where a
CPU forces a change; each change is marked **deviation** and explained in docs/deviations.md.
"""

from __future__ import annotations

import copy

from ._native import H1_UPPER_BODY
from .env import env_spec, list_envs

# Shared by every skill.
BASE = {
    # Deviation: 4096 envs × 60 steps per iteration is a GPU budget. 256 × 24 = 6,144 transitions
    # per iteration keeps an iteration near one second on two cores.
    "num_envs": 256,
    "num_steps_per_env": 24,
    "max_iterations": 3000,
    "save_interval": 100,
    "seed": 5,
    "check_for_nan": True,
    "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
    "actor": {
        "class_name": "MLPModel",
        "hidden_dims": [512, 256, 128],
        "activation": "elu",
        "obs_normalization": True,
        # Direct (not log) std, initialised at 1.0, as the official ActorCritic.
        "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"},
    },
    "critic": {
        "class_name": "MLPModel",
        "hidden_dims": [768, 256, 128],
        "activation": "elu",
        "obs_normalization": True,
    },
    "algorithm": {
        "class_name": "PPO",
        "num_learning_epochs": 2,
        "num_mini_batches": 4,
        "clip_param": 0.2,
        "gamma": 0.994,
        "lam": 0.9,
        "value_loss_coef": 1.0,
        "entropy_coef": 0.001,
        # Deviation (quirk 23): the official 1e-5 is also the adaptive schedule's floor, so it can
        # only rise; we start at rsl-rl's 1e-3 with the same adaptive KL target.
        "learning_rate": 1e-3,
        "max_grad_norm": 1.0,
        "optimizer": "adamw",
        "use_clipped_value_loss": True,
        "schedule": "adaptive",
        "desired_kl": 0.01,
    },
    # The learning curve (curves.LearningCurve): sb-eval's accuracy on evaluation seed 1 (a
    # selection seed: report on others) every `interval` iterations; interval 0 turns it off.
    "eval": {"interval": 100, "rollouts": 16, "seed": 1},
}

# rsl-rl's symmetry extension (`sb-train skill h1_walking|h1_reaching --symmetry`): a mirror loss,
# MSE between the actions for mirrored observations and the mirrored actions (skillblender/
# symmetry.py). Measured: data augmentation alone left a warm-started, left-turning policy as
# asymmetric as before over 530 iterations (symmetry loss 1.33 → 1.48, still no right turns):
# PPO clips the mirrored samples' ratios, which start far from 1, so they carry no gradient.
# Reaching uses the same loss with its own mirror (both hands swap).
SYMMETRY = {
    skill: {
        "use_data_augmentation": False,
        "use_mirror_loss": True,
        "mirror_loss_coeff": 0.5,
        "data_augmentation_func": f"skillblender.symmetry:{func}",
    }
    for skill, func in (("h1_walking", "mirror_walking"), ("h1_reaching", "mirror_reaching"))
}

# Per-skill differences (none of the official ones differ in PPO settings).
SKILLS: dict[str, dict] = {
    "h1_walking": {"max_iterations": 6000},
    "h1_reaching": {"max_iterations": 3000},
    "h1_squatting": {"max_iterations": 3000},
    "h1_stepping": {"max_iterations": 3000},
}


# High-level tasks (docs/reference.md §3, §4): the blender over frozen skills, trained by PPO from the
# task env's reward alone, the same recipe for every task (docs/rl-blender.md has what each setting
# buys). Skills and the task goal width are filled in from the env when the run is built.
# - Exploration noise on the blender's outputs (subgoals, weight logits), which the env blends in
#   Rust (`BlenderOutputModel` + `rsl.BlendingEnv`): per-step noise on the 19 blended joints, the
#   official way (`BlendedModel`, `--set actor.class_name=skillblender.hierarchical:BlendedModel`),
#   is largely cancelled by the closed-loop skills underneath, and needs torch skills in every step.
# - The high level acts every `actor.hold` control steps (0.1 s), a semi-MDP: γ and λ per decision are
#   set so that GAE credits seconds (γ = 0.994⁵ ≈ 0.97 keeps the official horizon).
BLENDER = {
    "actor": {
        "class_name": "skillblender.hierarchical:BlenderOutputModel",
        "per_joint": True,
        "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3, "std_type": "scalar"},
        "hold": 5,
        # PPO acts on one shared logit per skill plus per-joint offsets (blend.shared_logit_basis),
        # the offsets' noise `offset_std` (None: init_std); the export is a plain per-joint blender.
        "shared_logits": False,
        "offset_std": None,
        # Jump start: the network starts out carrying the task goal values that the task's spec
        # names (`goal_passthrough`) into that skill's subgoal (build.jump_start).
        "goal_passthrough": False,
        # Per-joint logits start `weight_prior` in favour of the skill each joint is for
        # (hierarchical.SKILL_JOINTS: legs walking, torso and arms reaching); 0: equal logits.
        "weight_prior": 0.0,
    },
    "algorithm": {"gamma": 0.97, "lam": 0.95},
    "eval": {"interval": 50},
}


def joint_noise(cfg: dict) -> dict:
    """`cfg` with the official blender's training instead of the recipe's (docs/reference.md §4.2):
    Gaussian noise (std 1.0) on the 19 blended joint actions, gradients through torch copies of the
    skills, one decision per control step (`BlendedModel`). Distillation and blenders with memory or
    a gate train this way."""
    actor = cfg["actor"]
    actor["class_name"] = "skillblender.hierarchical:BlendedModel"
    actor["distribution_cfg"]["init_std"] = 1.0
    for key in ("hold", "goal_passthrough", "shared_logits", "offset_std", "posture"):
        actor.pop(key, None)
    return cfg


# Where a task's goal values already are a skill's subgoal, from the task's Rust spec
# (`goal_passthrough`): FarReach's goal block is reaching's (wrist − target), BoxPush's values 3:9
# are wrist − cube, ButtonPress's the left wrist − button. A blender can start out carrying them into
# that subgoal (hierarchical.init_goal_passthrough): `distill --goal-passthrough`, and the RL
# recipe's jump start (`actor.goal_passthrough`).
def goal_passthrough(task: str) -> dict | None:
    p = env_spec(task).get("goal_passthrough")
    return None if p is None else {"skill": p[0], "goal": [p[1], p[2]]}


_TASK_NAMES = [t for t in list_envs() if env_spec(t)["kind"] == "task"]
GOAL_PASSTHROUGH = {t: g for t in _TASK_NAMES if (g := goal_passthrough(t))}

# A gated subgoal per task whose script reports its mode (`ScriptedBlender.push_modes`): which
# skill's subgoal the gate switches (skillblender.blend.apply_gate; `distill --gate`), from the
# task's spec (`gated_skill`).
GATED_SKILL = {t: g for t in _TASK_NAMES if (g := env_spec(t).get("gated_skill"))}

# The mirror rule a task's script runs some episodes in, from its spec (`mirror`; BoxPush: pushes to
# the left as the mirror image of pushes to the right, skillblender/mirror.py). Its blenders train
# in the same mirror (`--set mirror=none` trains without it).
SCRIPT_MIRROR = {t: m for t in _TASK_NAMES if (m := env_spec(t).get("mirror"))}

# Per-task differences from BLENDER, all from the task's spec: a new task needs no entry here.
TASK_SETTINGS: dict[str, dict] = {t: {"mirror": m} for t, m in SCRIPT_MIRROR.items()}


class Replace:
    """In a config overlay: this value replaces the base's section instead of merging into it."""

    def __init__(self, value: dict):
        self.value = value


def _merge(base: dict, extra: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, Replace):
            out[k] = copy.deepcopy(v.value)
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _task_config(name: str) -> dict:
    return _merge(BLENDER, {"max_iterations": 3000, **TASK_SETTINGS.get(name, {})})


TASKS: dict[str, dict] = {name: _task_config(name) for name in _TASK_NAMES}


def add_declared(name: str) -> None:
    """Gives a task or skill declared after import (skillblender.tasks.declare_task) its config: a
    task the recipe's, a skill the skills' PPO settings."""
    if env_spec(name)["kind"] == "skill":
        SKILLS.setdefault(name, {"max_iterations": 3000})
        return
    TASKS.setdefault(name, _task_config(name))
    if (g := goal_passthrough(name)) is not None:
        GOAL_PASSTHROUGH.setdefault(name, g)


# Skills declared as data (SKILLBLENDER_TASKS) train with the skills' PPO settings.
for _name in list_envs():
    if env_spec(_name)["kind"] == "skill" and env_spec(_name)["declared"]:
        add_declared(_name)


# The rows of the paper's Tables 1 and 2 (`sb-train task <t> --variant NAME`): the task's env,
# reward, evaluation and (where they blend) frozen skills as the recipe, one difference each.
VARIANTS: dict[str, dict] = {
    # A flat actor-critic: the task observation (goal, clock, proprioception) in, the 19 joint
    # actions out, one decision per control step; the skills' PPO settings.
    "ppo": {"actor": Replace(BASE["actor"]), "algorithm": {"gamma": BASE["algorithm"]["gamma"], "lam": 0.95}},
    # One weight per skill, broadcast to every joint.
    "scalar": {"actor": {"per_joint": False}},
    # The blender over one of the two skills.
    "no_locomotion": {"blend_skills": ["h1_reaching"]},
    "no_manipulation": {"blend_skills": ["h1_walking"]},
    # ExBody-style: one whole-body tracker (a walking trained while the env moved its torso and
    # arms, assets/policies/h1_walking_arms) commanded in Puppeteer's fashion: a velocity command
    # and torso and arm targets, offsets from the default pose within the ranges the tracker was
    # trained on (crates/sb-blend/src/blend.rs, `Posture`).
    "exbody": {
        "blend_skills": ["h1_walking_arms"],
        "actor": {
            "per_joint": False,
            "posture": {k: [u[i] for u in H1_UPPER_BODY] for i, k in enumerate(("joints", "low", "high"))},
        },
    },
}


def train_config(name: str, variant: str | None = None) -> dict:
    """The full rsl-rl runner config of a skill or a task (a task's `variant`: a Tables row)."""
    if name in SKILLS:
        if variant:
            raise KeyError(f"variants are rows of the task tables; {name} is a skill")
        return _merge(BASE, SKILLS[name])
    if name in TASKS:
        cfg = _merge(BASE, TASKS[name])
        if variant:
            if variant not in VARIANTS:
                raise KeyError(f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
            cfg = _merge(cfg, {**VARIANTS[variant], "variant": variant})
        return cfg
    raise KeyError(f"no training config for {name!r} (known: {', '.join([*SKILLS, *TASKS])})")


def blends(cfg: dict) -> bool:
    """Whether a task config's actor is a blender over frozen skills (not the flat PPO row)."""
    return cfg["actor"]["class_name"].endswith((":BlendedModel", ":BlenderOutputModel"))


def is_task(name: str) -> bool:
    """Whether `name` is a task (a blender over skills), from the env's Rust spec."""
    return env_spec(name)["kind"] == "task"
