"""A run's training settings from the command line: --env, --set (only keys the config has, with
a value of the same kind), --logger and the flags kept in config.json, each checked before anything
is written; and what a resumed run's flags change."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from .configs import TASKS
from .errors import CliError


def kind(v) -> str:
    if isinstance(v, bool):
        return "true or false"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a number"
    return {str: "text", list: "a list", dict: "an object"}.get(type(v), type(v).__name__)


def same_kind(old, new) -> bool:
    if old is None:
        return True
    if isinstance(old, bool) or isinstance(new, bool):
        return isinstance(old, bool) and isinstance(new, bool)
    if isinstance(old, float):
        return isinstance(new, (int, float))
    return type(old) is type(new)


def set_config(cfg: dict, kv: str) -> None:
    """Applies one `--set a.b.c=VALUE` override to the runner config (VALUE read as JSON, else text).
    Only keys the config already has can be set, with a value of the same kind, so a typo or
    `learning_rate=fast` is an error here instead of a silent no-op or a crash inside rsl-rl."""
    key, sep, raw = kv.partition("=")
    if not sep:
        raise CliError(f"--set {kv!r}: expected KEY=VALUE, e.g. algorithm.desired_kl=0.005")
    *parents, leaf = key.split(".")
    node = cfg
    for k in parents:
        if not isinstance(node.get(k), dict):
            raise CliError(f"--set {kv!r}: the config has no section {k!r}")
        node = node[k]
    if leaf not in node:
        raise CliError(f"--set {kv!r}: unknown key {leaf!r} (known here: {', '.join(node)})")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    if not same_kind(node[leaf], value):
        raise CliError(f"--set {kv!r}: {key} takes {kind(node[leaf])} (default {json.dumps(node[leaf])})")
    node[leaf] = float(value) if isinstance(node[leaf], float) else value


LOG_WRITERS = {"wandb": ("WandbLogWriter", "wandb"), "neptune": ("NeptuneLogWriter", "neptune")}


def logger_config(name: str, project: str | None):
    """rsl-rl's `logger` setting for `--logger`: TensorBoard (the default, under <run>/tensorboard),
    or Weights & Biases / Neptune, whose package must be installed."""
    if name == "tensorboard":
        return "tensorboard"
    writer, module = LOG_WRITERS[name]
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CliError(f"--logger {name} needs the {module} package: pip install {module}")
    return {"class_name": writer, "project_name": project or "skillblender"}


def requested_config(base: dict, args) -> dict:
    """`base` with the command line's --env, --set and --num-envs applied (a new dict)."""
    cfg = copy.deepcopy(base)
    for kv in getattr(args, "env", None) or []:
        key, _, value = kv.partition("=")
        try:
            cfg.setdefault("env_overrides", {})[key] = float(value)
        except ValueError:
            raise CliError(f"--env {kv!r}: expected KEY=NUMBER") from None
    for kv in getattr(args, "set", None) or []:
        set_config(cfg, kv)
    if getattr(args, "logger", None):
        cfg["logger"] = logger_config(args.logger, args.log_project)
    if getattr(args, "symmetry", False):  # on; without the flag a resumed run keeps what it had
        from .configs import SYMMETRY

        if getattr(args, "skill", None) not in SYMMETRY:
            raise CliError(f"--symmetry mirrors the {' and '.join(SYMMETRY)} layouts only")
        cfg["algorithm"]["symmetry_cfg"] = copy.deepcopy(SYMMETRY[args.skill])
    legs = getattr(args, "legs_on_walking", None)
    if legs is not None:  # like --symmetry: a resumed run keeps what it had without the flag
        if getattr(args, "skill", None) == "h1_walking":
            raise CliError("--legs-on-walking hands a skill's legs to walking; h1_walking drives its own")
        if not (Path(legs) / "policy.json").is_file():
            raise CliError(f"--legs-on-walking {legs}: no exported policy there (policy.json)")
        share = 0.5 if args.legs_share is None else args.legs_share
        if not 0.0 <= share <= 1.0:
            raise CliError(f"--legs-share must be in [0, 1], got {share}")
        cfg["legs_on_walking"] = {"policy": str(Path(legs).resolve()), "share": share}
    elif getattr(args, "legs_share", None) is not None:
        if "legs_on_walking" not in cfg:
            raise CliError("--legs-share needs --legs-on-walking")
        cfg["legs_on_walking"] = {**cfg["legs_on_walking"], "share": args.legs_share}
    task = getattr(args, "in_task", None)
    if task is not None:  # like --legs-on-walking: a resumed run keeps what it had without the flag
        if "in_task" in cfg:
            raise CliError(
                f"--in-task: this run already trains inside {cfg['in_task']['task']}; a resumed run keeps its task"
            )
        if not getattr(args, "task_skills", None):
            raise CliError("--in-task needs --task-skills DIR: the skills the task's script blends")
        if task not in TASKS:
            raise CliError(f"--in-task {task}: not a task (known: {', '.join(TASKS)})")
        if "legs_on_walking" in cfg:
            raise CliError("--in-task and --legs-on-walking both drive the legs: pick one")
        from . import _native

        try:
            names = list(_native.ScriptedBlender(task, str(args.task_skills)).skill_names)
        except (KeyError, ValueError) as e:
            raise CliError(f"--in-task {task} --task-skills {args.task_skills}: {e}") from None
        if args.skill not in names:
            raise CliError(f"--in-task {task}: its script blends {', '.join(names)}, not {args.skill}")
        cfg["in_task"] = {"task": task, "skills": str(Path(args.task_skills).resolve())}
    elif getattr(args, "task_skills", None):
        raise CliError("--task-skills needs --in-task")
    driver = getattr(args, "task_driver", None)
    if driver is not None:  # a resumed in-task run may switch to a blender (from the script it started with)
        if "in_task" not in cfg:
            raise CliError("--task-driver needs --in-task (or a resumed in-task run)")
        from . import _native
        from .in_task import check_driver

        spec = cfg["in_task"]
        skills = spec["skills"] if Path(spec["skills"]).is_absolute() else Path(args.resume) / spec["skills"]
        try:
            check_driver(spec["task"], driver, list(_native.ScriptedBlender(spec["task"], str(skills)).skill_names))
        except ValueError as e:
            raise CliError(f"--task-driver: {e}") from None
        spec["driver"] = str(Path(driver).resolve())
    if args.num_envs is not None:
        cfg["num_envs"] = args.num_envs
    check_values(cfg)
    return cfg


# Settings that must be a positive integer, or a finite number in a range, for PPO to run at all.
POSITIVE_INTS = (
    "num_envs",
    "num_steps_per_env",
    "max_iterations",
    "save_interval",
    "actor.hold",
    "algorithm.num_learning_epochs",
    "algorithm.num_mini_batches",
    "eval.rollouts",
)


NUMBER_RANGES = {
    "algorithm.learning_rate": (0.0, None),
    "algorithm.gamma": (0.0, 1.0),
    "algorithm.lam": (0.0, 1.0),
    "algorithm.clip_param": (0.0, None),
    "algorithm.desired_kl": (0.0, None),
    "algorithm.max_grad_norm": (0.0, None),
    "algorithm.entropy_coef": (None, None),
    "algorithm.value_loss_coef": (None, None),
    "actor.distribution_cfg.init_std": (0.0, None),
    "actor.offset_std": (0.0, None),
}


def check_values(cfg: dict) -> None:
    """The whole config after every override (so the order of flags never matters): counts are
    positive integers, rates finite and in range; a bad one is refused before anything is written."""

    def get(key):
        node = cfg
        for k in key.split("."):
            if not isinstance(node, dict) or k not in node:
                return None
            node = node[k]
        return node

    for key in POSITIVE_INTS:
        v = get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise CliError(f"{key} must be a positive integer, got {json.dumps(v)}")
    for key, (lo, hi) in NUMBER_RANGES.items():
        v = get(key)
        if v is None:
            continue
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not np.isfinite(v)
            or (lo is not None and v <= lo)
            or (hi is not None and v > hi)
        ):
            bounds = " and ".join(b for b in (lo is not None and f"> {lo:g}", hi is not None and f"≤ {hi:g}") if b)
            raise CliError(f"{key} must be a finite number{' ' + bounds if bounds else ''}, got {v}")
    interval = get("eval.interval")
    if interval is not None and (isinstance(interval, bool) or not isinstance(interval, int) or interval < 0):
        raise CliError(f"eval.interval must be an integer ≥ 0 (0: no learning curve), got {json.dumps(interval)}")


def changes(old, new, prefix="") -> dict:
    """Dotted key → [old, new] for every value that differs."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = {}
        for k in sorted(set(old) | set(new), key=str):
            out.update(changes(old.get(k), new.get(k), f"{prefix}{k}."))
        return out
    return {} if old == new else {prefix[:-1]: [old, new]}
