"""sb-train: PPO training on CPU (rsl-rl-lib) of the primitive skills and of the blender policies
of the high-level tasks, with checkpoints and resume.

    sb-train skill h1_reaching --out runs/reaching [--iterations N] [--num-envs M] [--seed S]
    sb-train task far_reach --out runs/far_reach [--skills-dir assets/policies]   # blender
    sb-train skill h1_reaching --out runs/reaching --resume runs/reaching   # continue a run
    sb-train export runs/reaching --to assets/policies/h1_reaching          # policy + curve
    sb-train skill h1_walking --out runs/w2 --init-from assets/policies/h1_walking  # warm start

A resumed run continues as it was: its config.json is the source of truth, a flag that
contradicts it is refused (or, with --change, applied and recorded), and without --iterations it
trains up to the iterations its first session planned. Ctrl-C or SIGTERM finishes the current
iteration, saves, exports and exits 130 or 143. docs/reliability.md lists every promise.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import datetime
import io
import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np

from .configs import TASKS, train_config

CHECKPOINT = "checkpoint.pt"
PROGRESS = "progress.csv"
CONFIG = "config.json"
PROGRESS_COLUMNS = ["iteration", "env_steps", "wall_s", "mean_reward", "mean_episode_length", "steps_per_s"]
# What sb-train writes into a run folder (what --force replaces).
RUN_FILES = (
    CONFIG,
    PROGRESS,
    CHECKPOINT,
    "checkpoints",
    "policy",
    "tensorboard",
    "skills",
    "eval.csv",
    "eval_curve.png",
)


class CliError(Exception):
    """A user error (bad flag, run folder or policy file). Raised where it is found; only `main()`
    turns it into the one-line `sb-train: error: …` and exit status 2 (`UsageExit`)."""


class UsageExit(SystemExit):
    """Exit status 2 carrying the error's message (what `main()` raises for a `CliError`)."""

    def __init__(self, message: str):
        super().__init__(2)
        self.message = message

    def __str__(self) -> str:
        return self.message


def _write_atomic(path: Path, text: str) -> None:
    """Readers see the old file or the new one, never half of one (a kill can come at any time)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def copy_policy(src: Path, dst: Path) -> None:
    """Copies an exported policy's two files (policy.json, policy.safetensors) into `dst`."""
    dst.mkdir(parents=True, exist_ok=True)
    for f in ("policy.json", "policy.safetensors"):
        shutil.copy(src / f, dst / f)


def _make_env(name: str, cfg: dict, seed: int, threads: int | None, num_envs: int):
    from . import make

    try:
        return make(name, num_envs, seed=seed, threads=threads, **cfg.get("env_overrides", {}))
    except OverflowError:
        raise CliError(f"--num-envs {num_envs}, --threads {threads} or --seed {seed}: out of range") from None
    except (ValueError, TypeError, MemoryError) as e:  # bad --env, --num-envs, --threads, --seed
        raise CliError(str(e)) from None


def _blends_in_env(name: str, cfg: dict) -> bool:
    """A `BlenderOutputModel` blender: PPO's actions are the blender's outputs, blended in the env."""
    from .configs import is_task

    return is_task(name) and cfg["actor"]["class_name"].endswith(":BlenderOutputModel")


def _rsl_env(name: str, env, cfg: dict, run_dir: Path | None = None):
    """The rsl-rl view of `env`: PPO's actions are joint targets, or for `BlenderOutputModel` the
    blender's outputs (exploration noise on them; the env blends the frozen skills)."""
    from .rsl import BlendingEnv, RslRlEnv

    if _blends_in_env(name, cfg):
        a = cfg["actor"]
        a["num_joints"] = env.num_actions
        return BlendingEnv(env, a["skills"], a["task_goal_dim"], a.get("per_joint", True), hold=a.get("hold", 1))
    if "legs_on_walking" in cfg:
        from .compose import LegsOnWalkingEnv

        legs = cfg["legs_on_walking"]
        policy = Path(legs["policy"]) if run_dir is None else run_dir / legs["policy"]
        try:
            return LegsOnWalkingEnv(env, policy, legs["share"], seed=cfg.get("seed", 0))
        except (OSError, ValueError, KeyError) as e:
            raise CliError(f"--legs-on-walking {legs['policy']}: {e}") from None
    return RslRlEnv(env)


def _new_runner(runner_class, rsl_env, cfg: dict):
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model summaries
        return runner_class(rsl_env, cfg, log_dir=None, device="cpu")


def _build(
    name: str,
    cfg: dict,
    seed: int,
    threads: int | None,
    skills_dir: Path | None = None,
    run_dir: Path | None = None,
    workers: int = 0,
    ray_address: str | None = None,
    root: Path | None = None,
):
    """(env, rsl_env, runner). With `workers`, the rollouts run on that many Ray actors
    (ray_rollouts.py): `env` is then a one-world env for the run's metadata, `rsl_env` their view.
    `cfg` records paths inside the run relative to it (`root`, default `run_dir`); the env and the
    runner get them resolved."""
    import torch

    from .configs import blends, is_task
    from .paths import policies_dir

    runner_class = _runner_class()
    torch.manual_seed(seed)
    np.random.seed(seed)
    if cfg.get("in_task"):
        return _build_in_task(name, cfg, seed, threads, run_dir, workers, runner_class)
    env = _make_env(name, cfg, seed, threads, 1 if workers else cfg["num_envs"])
    if cfg.get("mirror") in (None, "none"):
        cfg.pop("mirror", None)
    elif workers:
        raise CliError("a blender with a mirror runs it in this process: it does not run with --workers")
    else:
        from .mirror import MirroredEpisodes

        try:
            env = MirroredEpisodes(env, cfg["mirror"])
        except (KeyError, ValueError) as e:  # an unknown rule, or one of another task
            raise CliError(f"mirror: {e}") from None
    if cfg.get("memory"):  # the blender remembers its episode (skillblender/memory.py)
        if workers:
            raise CliError("a blender with memory keeps it in this process: it does not run with --workers")
        from .memory import EpisodeMemory

        try:
            env = EpisodeMemory(env, **cfg["memory"])
        except (AttributeError, TypeError, ValueError) as e:  # a skill env, a task without a gait clock, bad keys
            raise CliError(f"memory: {e}") from None
    if is_task(name) and blends(cfg) and "skills" not in cfg["actor"]:
        # A new blender run copies its frozen skills into the run: resuming or exporting it later
        # uses exactly these, whatever happens to assets/policies meanwhile.
        source = Path(skills_dir) if skills_dir else policies_dir()
        names = cfg.get("blend_skills") or env.task_skills
        if not set(names) <= set(env.task_skills):
            raise CliError(f"blend_skills {', '.join(names)}: {name} blends {', '.join(env.task_skills)}")
        paths = []
        for s in names:
            src = source / s
            if not (src / "policy.json").is_file():
                raise CliError(f"skill policy {src} not found (train it, or pass --skills-dir)")
            if run_dir:
                copy_policy(src, run_dir / "skills" / s)
            paths.append(str(Path("skills") / s) if run_dir else str(src.resolve()))
        cfg["actor"]["skills"] = paths
        cfg["actor"]["task_goal_dim"] = env.obs_layout["goal"].stop
    if cfg.get("memory"):  # the skills read the task observation, not the memory after it
        cfg["actor"]["task_obs_dim"] = env.task_obs_dim
    legs = cfg.get("legs_on_walking")
    if legs and run_dir:
        # Like a blender's skills: the run keeps its own copy of the walking that drives the legs,
        # named relative to the run so that the run folder can move (checkpoints/, a fresh machine).
        own = Path("legs") / "h1_walking"
        src = Path(legs["policy"]) if Path(legs["policy"]).is_absolute() else run_dir / legs["policy"]
        if src.resolve() != (run_dir / own).resolve():
            copy_policy(src, run_dir / own)
        legs["policy"] = str(own)
    cfg = _with_passthrough(_resolved(cfg, root or run_dir), name)
    if workers:
        from . import ray_rollouts

        if legs:
            raise CliError("--legs-on-walking runs the walking policy in this process: it does not run with --workers")

        try:
            rsl_env = ray_rollouts.RayEnv(name, cfg, seed, workers, threads or 1, ray_address)
        except (ImportError, ValueError) as e:
            raise CliError(str(e)) from None
        runner_class = ray_rollouts.runner_class(runner_class)
        if _blends_in_env(name, cfg):
            cfg["actor"]["num_joints"] = env.num_actions
    else:
        rsl_env = _rsl_env(name, env, cfg, run_dir)
    return env, rsl_env, _new_runner(runner_class, rsl_env, cfg)


def _resolved(cfg: dict, root: Path | None) -> dict:
    """A copy of `cfg` whose blender skill paths (relative to the run) are absolute, each checked."""
    skills = cfg.get("actor", {}).get("skills")
    if not skills:
        return cfg
    out = copy.deepcopy(cfg)
    paths = []
    for s in skills:
        if not Path(s).is_absolute() and root is None:
            raise CliError(f"the run names its skill {s} relative to its folder, which is not known here")
        path = Path(s) if Path(s).is_absolute() else root / s
        if not (path / "policy.json").is_file() or not (path / "policy.safetensors").is_file():
            raise CliError(
                f"the run's frozen skill {path} is missing (policy.json, policy.safetensors): the run "
                "blends its own copy of each skill; restore it, or start a new run"
            )
        paths.append(str(path.resolve()))
    out["actor"]["skills"] = paths
    return out


def _with_passthrough(cfg: dict, task: str) -> dict:
    """The runner's config for `actor.goal_passthrough` (the recipe's jump start): each hidden
    layer k units wider, k = the task goal values its spec passes into a skill's subgoal."""
    if "goal_passthrough" not in cfg.get("actor", {}):
        return cfg
    from .configs import goal_passthrough

    out = copy.deepcopy(cfg)
    if out["actor"].pop("goal_passthrough"):
        spec = goal_passthrough(task)
        if spec is None:
            raise CliError(f"actor.goal_passthrough: {task}'s spec passes no goal values into a subgoal")
        k = spec["goal"][1] - spec["goal"][0]
        out["actor"]["hidden_dims"] = [h + k for h in out["actor"]["hidden_dims"]]
    return out


def jump_start(runner, rsl_env, task: str, steps: int) -> int:
    """`actor.goal_passthrough`: the actor's observation normaliser learns the statistics of
    `steps` PPO steps of its initial policy, then stays frozen, and the network is set to carry the
    task goal values into the skill's subgoal (hierarchical.init_goal_passthrough). Returns the
    control steps it took."""
    import torch

    from .configs import goal_passthrough
    from .hierarchical import init_goal_passthrough

    actor, spec = runner.alg.actor, goal_passthrough(task)
    norm = actor.obs_normalizer
    obs = rsl_env.get_observations()
    with torch.no_grad():  # not inference mode: the normaliser's buffers are trained with later
        for _ in range(steps):
            norm.update(obs["policy"])
            obs, _, _, _ = rsl_env.step(actor(obs))
    freeze_normalizer(actor)
    init_goal_passthrough(actor, spec["skill"], tuple(spec["goal"]))
    return steps * rsl_env.num_envs * getattr(actor, "hold", 1)


def freeze_normalizer(actor) -> None:
    """The actor's observation normaliser keeps its statistics from now on (a passthrough reads
    them): `until` is not saved in a checkpoint, so a resumed run calls this again."""
    norm = actor.obs_normalizer
    if hasattr(norm, "until"):
        norm.until = int(norm.count)


def _build_in_task(
    name: str, cfg: dict, seed: int, threads: int | None, run_dir: Path | None, workers: int, runner_class
):
    """`_build` for `--in-task` (in_task.py): the env is the task's, PPO's actions the skill's inside
    the task's script; the returned env is a one-world skill env, for warm starts and exports."""
    from .in_task import SkillInTaskEnv, copy_driver, task_env_for_script

    if workers:
        raise CliError("--in-task runs the task's script in this process: it does not run with --workers")
    spec = cfg["in_task"]
    # Like --legs-on-walking: the run keeps its own copy of the skills, named relative to the run.
    own = Path("task_skills")
    src = Path(spec["skills"]) if Path(spec["skills"]).is_absolute() or run_dir is None else run_dir / spec["skills"]
    if run_dir is not None and src.resolve() != (run_dir / own).resolve():
        for skill in sorted(p.parent.name for p in src.glob("*/policy.json")):
            copy_policy(src / skill, run_dir / own / skill)
        spec["skills"], src = str(own), run_dir / own
    driver = spec.get("driver")
    if driver is not None:  # the same: the run keeps its own copy of the blender that drives it
        driver = Path(driver) if Path(driver).is_absolute() or run_dir is None else run_dir / driver
        if run_dir is not None and driver.resolve() != (run_dir / "task_driver").resolve():
            copy_driver(driver, run_dir / "task_driver")
            spec["driver"], driver = "task_driver", run_dir / "task_driver"
    task_env = task_env_for_script(_make_env(spec["task"], cfg, seed, threads, cfg["num_envs"]))
    try:
        rsl_env = SkillInTaskEnv(task_env, name, src, driver)
    except (OSError, KeyError, ValueError) as e:
        raise CliError(f"--in-task {spec['task']}: {e}") from None
    skill_env = _make_env(name, {}, seed, 1, 1)
    runner = _new_runner(runner_class, rsl_env, cfg)
    # The skill's observation normaliser stays as the skill was trained: the task shows it other
    # statistics (the script's subgoals in a push), and refining them moves every action the
    # skill takes, whatever PPO learns (measured with BoxPush's script over reaching).
    norm = runner.alg.get_policy().obs_normalizer
    if hasattr(norm, "until"):
        norm.until = 0
    return skill_env, rsl_env, runner


def _runner_class():
    from rsl_rl.runners import OnPolicyRunner

    class Runner(OnPolicyRunner):
        """rsl-rl's runner. Checkpoints live in the run folder, written by `_save` with their
        training infos; the saves `learn()` makes on its own (no infos, into the logger's folder)
        are skipped."""

        def save(self, path: str, infos: dict | None = None) -> None:
            if infos is not None:
                super().save(path, infos)

    return Runner


def warm_start(actor, policy_dir: Path, env) -> None:
    """Copies an exported policy's weights and normaliser into a fresh actor (the critic and the
    optimizer start fresh): continues a skill across sessions when only the export survived."""
    import torch

    from .export import PolicyError, load_policy

    try:
        p = load_policy(policy_dir)
    except PolicyError as e:
        raise CliError(f"--init-from: {e}") from None
    if p.meta["env"] != env.name or p.obs_dim != env.num_obs:
        raise CliError(
            f"--init-from {policy_dir} is a {p.meta['env']} policy with {p.obs_dim} inputs, "
            f"not {env.name} with {env.num_obs}"
        )
    for skill in getattr(actor, "frozen", []):  # a blender: only over the skills it was trained with
        theirs = Path(policy_dir) / "skills" / skill.name / "policy.safetensors"
        if not theirs.is_file() or theirs.read_bytes() != skill.files["policy.safetensors"]:
            raise CliError(
                f"--init-from {policy_dir} was not trained over the {skill.name} policy this run blends "
                f"({skill.dir}); pass the same --skills-dir"
            )
    theirs, ours = p.meta.get("blend", {}).get("mirror"), getattr(env, "mirror_rule", None)
    if theirs != ours:
        raise CliError(
            f"--init-from {policy_dir} runs with the mirror {theirs or 'none'}, this run with "
            f"{ours or 'none'} (--set mirror=...)"
        )
    linears = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)]
    if [linears[0].in_features] + [layer.out_features for layer in linears] != p.meta["layers"]:
        raise CliError(f"--init-from {policy_dir} has layers {p.meta['layers']}, the config builds others")
    with torch.no_grad():
        for layer, w, b in zip(linears, p.weights, p.biases):
            layer.weight.copy_(torch.from_numpy(w))
            layer.bias.copy_(torch.from_numpy(b))
        # Through the normaliser's state dict (its saved form), shaped as it stores them; a long
        # history (count) so that new data refines the statistics instead of replacing them.
        norm = actor.obs_normalizer
        state = norm.state_dict()
        mean, std = torch.from_numpy(p.mean), torch.from_numpy(p.std)
        state.update(
            _mean=mean.reshape(state["_mean"].shape),
            _std=std.reshape(state["_std"].shape),
            _var=(std**2).reshape(state["_var"].shape),
            count=torch.tensor(10**7),
        )
        norm.load_state_dict(state)


def _kind(v) -> str:
    if isinstance(v, bool):
        return "true or false"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a number"
    return {str: "text", list: "a list", dict: "an object"}.get(type(v), type(v).__name__)


def _same_kind(old, new) -> bool:
    if old is None:
        return True
    if isinstance(old, bool) or isinstance(new, bool):
        return isinstance(old, bool) and isinstance(new, bool)
    if isinstance(old, float):
        return isinstance(new, (int, float))
    return type(old) is type(new)


def _set_config(cfg: dict, kv: str) -> None:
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
    if not _same_kind(node[leaf], value):
        raise CliError(f"--set {kv!r}: {key} takes {_kind(node[leaf])} (default {json.dumps(node[leaf])})")
    node[leaf] = float(value) if isinstance(node[leaf], float) else value


LOG_WRITERS = {"wandb": ("WandbLogWriter", "wandb"), "neptune": ("NeptuneLogWriter", "neptune")}


def _logger_config(name: str, project: str | None):
    """rsl-rl's `logger` setting for `--logger`: TensorBoard (the default, under <run>/tensorboard),
    or Weights & Biases / Neptune, whose package must be installed."""
    if name == "tensorboard":
        return "tensorboard"
    writer, module = LOG_WRITERS[name]
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CliError(f"--logger {name} needs the {module} package: pip install {module}")
    return {"class_name": writer, "project_name": project or "skillblender"}


def _requested_config(base: dict, args) -> dict:
    """`base` with the command line's --env, --set and --num-envs applied (a new dict)."""
    cfg = copy.deepcopy(base)
    for kv in getattr(args, "env", None) or []:
        key, _, value = kv.partition("=")
        try:
            cfg.setdefault("env_overrides", {})[key] = float(value)
        except ValueError:
            raise CliError(f"--env {kv!r}: expected KEY=NUMBER") from None
    for kv in getattr(args, "set", None) or []:
        _set_config(cfg, kv)
    if getattr(args, "logger", None):
        cfg["logger"] = _logger_config(args.logger, args.log_project)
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
    _check_values(cfg)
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
}


def _check_values(cfg: dict) -> None:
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


def _changes(old, new, prefix="") -> dict:
    """Dotted key → [old, new] for every value that differs."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = {}
        for k in sorted(set(old) | set(new), key=str):
            out.update(_changes(old.get(k), new.get(k), f"{prefix}{k}."))
        return out
    return {} if old == new else {prefix[:-1]: [old, new]}


def _save(runner, out: Path, env_steps: int, wall: float, keep: bool = False) -> None:
    tmp = out / (CHECKPOINT + ".tmp")
    runner.save(str(tmp), infos={"env_steps": env_steps, "wall_s": wall})
    if keep:  # a numbered copy per save, for choosing a checkpoint afterwards (as legged_gym's model_N.pt)
        (out / "checkpoints").mkdir(exist_ok=True)
        shutil.copy(tmp, out / "checkpoints" / f"model_{runner.current_learning_iteration + 1}.pt")
    os.replace(tmp, out / CHECKPOINT)


class _Stop:
    """Ctrl-C and `kill` (SIGTERM): the first lets the current iteration finish, then the run saves,
    exports and exits 128 + the signal; a second stops at once, leaving the last checkpoint as it
    was. Installed explicitly: background jobs start with SIGINT ignored."""

    def __init__(self):
        self.signum = 0
        self.previous = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}

    def __call__(self, signum, frame):
        if self.signum:
            raise KeyboardInterrupt
        self.signum = signum
        print(
            f"\nsb-train: {signal.Signals(signum).name}: stopping after this iteration "
            "(again to stop at once, without saving)",
            file=sys.stderr,
            flush=True,
        )

    def restore(self):
        for s, h in self.previous.items():
            signal.signal(s, h)


def _read_config(run: Path) -> dict:
    try:
        meta = json.loads((run / CONFIG).read_text())
        if not isinstance(meta, dict) or not {"skill", "seed", "train"} <= set(meta):
            raise ValueError("not an sb-train config")
        if not (isinstance(meta["skill"], str) and isinstance(meta["seed"], int) and isinstance(meta["train"], dict)):
            raise ValueError("its skill, seed or train is not a name, an integer and a settings object")
        return meta
    except (OSError, ValueError) as e:
        raise CliError(f"{run / CONFIG} is missing or unreadable ({e}); it is the run's record") from None


def _is_run(d: Path) -> bool:
    try:
        _read_config(d)
        return True
    except CliError:
        return (d / CHECKPOINT).is_file()


def _check_new_out(out: Path, force: bool) -> None:
    """A new run goes into a missing or empty folder; anything else only with --force."""
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} is a file, not a folder")
    if not out.is_dir() or not any(out.iterdir()) or force:
        return
    if (out / CHECKPOINT).exists():
        raise CliError(
            f"{out} already holds a run; pass --resume {out} to continue it, --force to start it "
            "over, or pick a new --out"
        )
    if _is_run(out):
        raise CliError(
            f"{out} holds a run stopped before its first checkpoint (nothing to resume); pass --force "
            "to start it over, or pick a new --out"
        )
    raise CliError(
        f"{out} is not empty and is not an sb-train run; pick a new --out (or pass --force to write "
        f"{', '.join(RUN_FILES)} into it)"
    )


ASIDE = ".sb-train-replaced"


def _set_aside(out: Path) -> Path | None:
    """--force: what an earlier run left in `out` is moved into `out/.sb-train-replaced`, so that
    nothing old mixes in and everything can be put back if the new run is refused."""
    if not out.is_dir():
        return None
    aside = out / ASIDE
    if aside.exists():  # left by a process killed while replacing: that older run is the one to keep
        _put_back(aside, out)
    aside.mkdir()
    for name in RUN_FILES:
        if (out / name).exists() or (out / name).is_symlink():
            os.replace(out / name, aside / name)
    return aside


def _put_back(aside: Path | None, out: Path) -> None:
    """Undoes `_set_aside`: the earlier run's files back in place of anything the refused one wrote."""
    if aside is None or not aside.is_dir():
        return
    for p in aside.iterdir():
        dst = out / p.name
        if dst.is_dir() and not dst.is_symlink():
            shutil.rmtree(dst)
        elif dst.exists() or dst.is_symlink():
            dst.unlink()
        os.replace(p, dst)
    aside.rmdir()


def _check_finite_actor(runner, checkpoint: Path) -> None:
    """A diverged checkpoint (a NaN or infinite weight in the actor or critic) is refused."""
    import torch

    for part in ("actor", "critic"):
        model = getattr(runner.alg, part, None)
        for name, t in model.state_dict().items() if model is not None else ():
            if torch.is_floating_point(t) and not torch.isfinite(t).all():
                raise CliError(
                    f"{checkpoint}: the {part}'s {name} is not finite (the run diverged); nothing was "
                    "loaded or written. Resume or export an earlier checkpoint (--keep-checkpoints)"
                )


def _restore_progress(resume: Path, out: Path, last_it: int) -> None:
    """progress.csv as of the restored checkpoint: rows after it (trained, then lost with the
    process) are dropped, so the curve never shows an iteration twice or steps going back."""
    rows = []
    if (resume / PROGRESS).is_file():
        with open(resume / PROGRESS, newline="") as f:
            for row in csv.reader(f):
                if len(row) == len(PROGRESS_COLUMNS) and row[0].isdigit() and int(row[0]) <= last_it:
                    rows.append(row)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(PROGRESS_COLUMNS)
    w.writerows(rows)
    _write_atomic(out / PROGRESS, buf.getvalue())


def _restore_eval_curve(resume: Path, out: Path, last_it: int) -> None:
    """eval.csv as of the restored checkpoint, as `_restore_progress` does for progress.csv."""
    if not (resume / EVAL_CURVE).is_file():
        return
    rows = [r for r in read_eval_curve(resume / EVAL_CURVE) if int(r["iteration"]) <= last_it]
    buf = io.StringIO()
    w = csv.DictWriter(buf, EVAL_COLUMNS, extrasaction="ignore")
    w.writeheader()
    w.writerows(rows)
    _write_atomic(out / EVAL_CURVE, buf.getvalue())


def _check_args(args) -> None:
    positive = {
        "--num-envs": args.num_envs,
        "--threads": args.threads,
        "--torch-threads": args.torch_threads,
        "--iterations": args.iterations,
    }
    for flag, v in positive.items():
        if v is not None and v < 1:
            raise CliError(f"{flag} must be ≥ 1, got {v}")
    if args.seed is not None and not 0 <= args.seed < 2**63:
        raise CliError(f"--seed must be in [0, 2^63), got {args.seed}")
    cores = os.cpu_count() or 1
    if args.torch_threads is not None and args.torch_threads > cores:
        raise CliError(f"--torch-threads {args.torch_threads}: this machine has {cores} cores")
    if args.workers is not None and not args.ray_address and args.workers > cores:
        raise CliError(f"--workers {args.workers}: this machine has {cores} cores (a bigger cluster: --ray-address)")
    if args.max_hours is not None and not args.max_hours > 0:
        raise CliError(f"--max-hours must be > 0, got {args.max_hours}")
    if (args.critic_warmup or 0) < 0:
        raise CliError(f"--critic-warmup must be ≥ 0, got {args.critic_warmup}")
    if args.resume and args.init_from:
        raise CliError("--init-from starts a new run from a policy; it cannot be combined with --resume")
    if args.resume and getattr(args, "variant", None):
        raise CliError("--variant applies to a new run; a resumed run keeps the config it started with")
    if args.resume and getattr(args, "skills_dir", None):
        raise CliError("--skills-dir applies to a new run; a resumed run keeps the skills it started with")
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be ≥ 1, got {args.workers}")
    if args.ray_address and not args.workers:
        raise CliError("--ray-address joins a Ray cluster for --workers; pass --workers N too")
    if args.workers and args.num_envs is not None and args.num_envs < args.workers:
        raise CliError(
            f"--num-envs {args.num_envs} cannot be split over --workers {args.workers} "
            "(each worker needs at least one env)"
        )


def train(args, argv: list[str] | None = None) -> tuple[Path, int]:
    """Runs (or resumes) a training run; returns its folder and the signal that stopped it (0: none)."""
    stop = _Stop()  # from the start: a Ctrl-C during setup stops before the first iteration
    try:
        return _train(args, argv, stop), stop.signum
    finally:
        stop.restore()


def _train(args, argv: list[str] | None, stop: _Stop) -> Path:
    _check_args(args)
    out = Path(args.out)
    resume = Path(args.resume) if args.resume else None
    session = {
        "started": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": list(argv) if argv is not None else sys.argv[1:],
    }
    if resume is None:
        _check_new_out(out, args.force)
        try:
            base = train_config(args.skill, getattr(args, "variant", None))
        except KeyError as e:
            raise CliError(str(e).strip("'\"")) from None
        sidecar = Path(args.init_from or "") / "policy.json"
        try:
            blend = json.loads(sidecar.read_text()).get("blend", {}) if args.init_from and sidecar.is_file() else {}
        except (ValueError, AttributeError) as e:  # not JSON, or not an object
            raise CliError(f"--init-from {args.init_from}: {sidecar} is not a policy sidecar ({e})") from None
        if blend.get("memory") or blend.get("gate"):
            from .configs import joint_noise

            joint_noise(base)  # such blenders train through torch skills (--set may change it; refused below)
        cfg = _requested_config(base, args)
        if args.init_from:
            # A blender with episode memory or a gate trains as it was exported: the env gives the
            # memory, the actor's network the gate's outputs (policy.json's blend section).
            if blend.get("memory"):
                cfg["memory"] = blend["memory"]
            if blend.get("gate"):
                cfg["actor"]["gate"] = blend["gate"]
        seed = cfg["seed"] if args.seed is None else args.seed
        iterations = cfg["max_iterations"] if args.iterations is None else args.iterations
        meta = {"skill": args.skill, "seed": seed, "train": cfg, "sessions": []}
    else:
        if not (resume / CHECKPOINT).is_file():
            raise CliError(f"cannot resume: {resume / CHECKPOINT} does not exist")
        meta = _read_config(resume)
        if meta["skill"] != args.skill:
            kind = "task" if meta["skill"] in TASKS else "skill"
            raise CliError(
                f"{resume} is a {meta['skill']} run, not {args.skill} "
                f"(sb-train {kind} {meta['skill']} --resume {resume})"
            )
        if out.resolve() != resume.resolve():
            _check_new_out(out, args.force)
        # The saved config is the source of truth: flags may repeat it; changing it needs --change.
        cfg = _requested_config(meta["train"], args)
        changes = _changes(meta["train"], cfg)
        if args.seed is not None and args.seed != meta["seed"]:
            changes["seed"] = [meta["seed"], args.seed]
        if changes and not args.change:
            said = "; ".join(f"{k} = {json.dumps(v[0])}, asked {json.dumps(v[1])}" for k, v in changes.items())
            raise CliError(
                f"--resume {resume}: the run was trained with {said}; a resumed run continues as it was "
                "(drop the flag, or pass --change to make the change and record it in config.json)"
            )
        seed = args.seed if args.seed is not None else meta["seed"]
        meta = {**meta, "seed": seed, "train": cfg, "sessions": list(meta.get("sessions", []))}
        if changes:
            session["changes"] = changes
        iterations = args.iterations
    if (cfg["actor"].get("gate") or cfg.get("memory")) and not cfg["actor"]["class_name"].endswith(":BlendedModel"):
        raise CliError(
            f"a blender with memory or a gated subgoal trains with the actor "
            f"skillblender.hierarchical:BlendedModel, not {cfg['actor']['class_name']} (its env blends "
            "the outputs of the task observation alone, without the gate)"
        )
    import torch  # after the checks: a bad flag is answered without loading torch
    from tqdm import tqdm

    torch.set_num_threads(args.torch_threads)

    workers = getattr(args, "workers", None) or 0
    if workers:
        session["workers"] = workers
    # --force replaces an earlier run only once the new one is built: until then its files are set
    # aside in the folder and put back if anything is refused.
    replacing = args.force and (resume is None or out.resolve() != resume.resolve())
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"--out {out}: cannot create the run folder ({e.strerror or e})") from None
    aside = _set_aside(out) if replacing else None
    try:
        if resume is not None and out.resolve() != resume.resolve() and (resume / "skills").is_dir():
            # Resumed into another folder: the run's own skill copies (named relative to it) go along.
            shutil.copytree(resume / "skills", out / "skills", dirs_exist_ok=True)
        env, rsl_env, runner = _build(
            args.skill,
            cfg,
            seed,
            args.threads,
            getattr(args, "skills_dir", None),
            out,
            workers=workers,
            ray_address=getattr(args, "ray_address", None),
        )
    except BaseException:
        _put_back(aside, out)
        if created:  # a refused new run leaves nothing behind
            shutil.rmtree(out, ignore_errors=True)
        raise
    try:
        return _train_with(
            args, out, resume, meta, session, cfg, seed, iterations, env, rsl_env, runner, stop, torch, tqdm, aside
        )
    finally:
        if hasattr(rsl_env, "close"):
            rsl_env.close()  # the Ray workers (and a local Ray instance that sb-train started)


def _train_with(
    args, out, resume, meta, session, cfg, seed, iterations, env, rsl_env, runner, stop, torch, tqdm, aside=None
):
    out.mkdir(parents=True, exist_ok=True)
    runner.logger.log_dir = str(out / "tensorboard")
    env_steps, wall0, start_it = 0, 0.0, 0
    try:
        if args.init_from:
            warm_start(runner.alg.actor, Path(args.init_from), env)
        if resume is not None:
            try:
                infos = runner.load(str(resume / CHECKPOINT))
            except Exception as e:  # noqa: BLE001 - torch raises many kinds; the message says which
                raise CliError(f"cannot resume from {resume / CHECKPOINT}: {str(e).splitlines()[0]}") from None
            _check_finite_actor(runner, resume / CHECKPOINT)
    except BaseException:
        _put_back(aside, out)
        raise
    if aside is not None:  # the new run stands: what it replaces goes
        shutil.rmtree(aside)
    if cfg["actor"].get("goal_passthrough"):
        if resume is None and not args.init_from:
            env_steps += jump_start(runner, rsl_env, args.skill, JUMP_START_STEPS)
        else:
            freeze_normalizer(runner.alg.actor)
    if resume is not None:
        env_steps, wall0 = int(infos["env_steps"]), float(infos["wall_s"])
        start_it = runner.current_learning_iteration + 1
        if iterations is None:
            # Up to the total the run was started for: what "continue" means after an interruption.
            planned = max((s.get("until_iteration", 0) for s in meta["sessions"]), default=0)
            if planned == 0:
                raise CliError(
                    f"{resume} does not record how many iterations it was started for; "
                    "pass --iterations N to train N more"
                )
            if planned <= start_it:
                raise CliError(
                    f"{resume} has completed the {planned} iterations it was started for; "
                    "pass --iterations N to train N more"
                )
            iterations = planned - start_it
        print(
            f"resuming {resume} after iteration {start_it - 1}: {iterations} more iteration"
            f"{'s' if iterations != 1 else ''}, up to {start_it + iterations}"
        )
        _restore_progress(resume, out, start_it - 1)
        _restore_eval_curve(resume, out, start_it - 1)
    else:
        _write_atomic(out / PROGRESS, ",".join(PROGRESS_COLUMNS) + "\n")
    session.update(start_iteration=start_it, until_iteration=start_it + iterations)
    meta["sessions"].append(session)
    _write_atomic(out / CONFIG, json.dumps(meta, indent=2) + "\n")

    last_it, env_steps, wall, reason, failure = _loop(
        args, cfg, env, rsl_env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm, torch
    )
    if runner.logger.writer is not None:
        runner.logger.stop_logging_writer()
    if last_it >= start_it:  # something was trained in this session: keep it
        _save(runner, out, env_steps, wall)
        from .export import export_actor

        export_actor(
            runner.alg.get_policy(),
            out / "policy",
            env=env,
            iterations=last_it + 1,
            env_steps=env_steps,
            extra={"seed": seed, "wall_s": round(wall, 1)},
        )
    session.update(ended_iteration=last_it, env_steps=env_steps, stopped=reason)
    _write_atomic(out / CONFIG, json.dumps(meta, indent=2) + "\n")
    if failure:
        kept = (
            f"saved and exported after iteration {last_it}"
            if last_it >= start_it
            else f"nothing trained in this session; {out / CHECKPOINT} is as it was"
        )
        raise TrainingError(f"{failure}: the run stopped; {kept}; continue with --resume {out}")
    if stop.signum and last_it < start_it:
        print(
            f"interrupted by {signal.Signals(stop.signum).name} before this session's first iteration; "
            "nothing was trained or saved"
        )
    elif stop.signum:
        print(
            f"interrupted by {signal.Signals(stop.signum).name}: saved and exported after iteration {last_it} "
            f"({env_steps:,} env steps); continue with --resume {out}"
        )
    else:
        print(
            f"done: {last_it + 1} iterations, {env_steps:,} env steps, {wall / 3600:.2f} h; policy in {out / 'policy'}"
        )
    return out


class TrainingError(Exception):
    """A run that had to stop (a lost Ray worker), after saving what was trained."""


class _StopTraining(Exception):
    """Leaves rsl-rl's `learn()` after a completed iteration: finished, --max-hours or a signal."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


EVAL_CURVE = "eval.csv"
EVAL_COLUMNS = ["iteration", "env_steps", "wall_s", "accuracy", "accuracy_std", "falls", "rollouts", "seed"]


# PPO steps of the initial policy whose observations set the normaliser for the jump start.
JUMP_START_STEPS = 24


class LearningCurve:
    """sb-eval's accuracy of the current actor every `interval` iterations, on one fixed evaluation
    seed (the config's `eval` section), into <run>/eval.csv and eval_curve.png: accuracy against
    env steps, read rather than reconstructed. The seed is one checkpoints are selected on; report
    on others."""

    def __init__(self, out: Path, env, spec: dict, threads: int | None):
        self.out, self.env, self.threads = out, env, threads or 1
        self.interval, self.rollouts, self.seed = int(spec["interval"]), int(spec["rollouts"]), int(spec["seed"])
        if not (out / EVAL_CURVE).is_file():
            _write_atomic(out / EVAL_CURVE, ",".join(EVAL_COLUMNS) + "\n")

    def measure(self, runner, it: int, env_steps: int, wall: float) -> dict:
        import tempfile

        from .evaluation import evaluate
        from .export import export_actor

        with tempfile.TemporaryDirectory(prefix="sb-curve-") as tmp:
            export_actor(
                runner.alg.get_policy(), Path(tmp) / "policy", env=self.env, iterations=it + 1, env_steps=env_steps
            )
            m = evaluate(
                self.env.name, Path(tmp) / "policy", rollouts=self.rollouts, seed=self.seed, threads=self.threads
            )
        row = {
            "iteration": it,
            "env_steps": env_steps,
            "wall_s": f"{wall:.1f}",
            "accuracy": m["accuracy"],
            "accuracy_std": m["accuracy_std"] if m["accuracy"] is not None else None,
            "falls": m["falls"],
            "rollouts": m["rollouts"],
            "seed": self.seed,
        }
        with open(self.out / EVAL_CURVE, "a", newline="") as f:
            csv.DictWriter(f, EVAL_COLUMNS).writerow(row)
        plot_eval_curve(self.out / EVAL_CURVE, self.out / "eval_curve.png", f"{self.env.name}: sb-eval accuracy")
        return row


def curve_line(row: dict) -> str:
    """One learning-curve measurement in words (its accuracy is None when every rollout fell
    before the metric's first sample)."""
    acc = "none (every rollout fell first)" if row["accuracy"] is None else f"{row['accuracy']:.4f}"
    return (
        f"iteration {row['iteration']}: sb-eval accuracy {acc} on seed {row['seed']}, "
        f"{row['falls']} of {row['rollouts']} fell"
    )


def read_eval_curve(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r.get("iteration", "").isdigit()]


def plot_eval_curve(csv_path: Path, png: Path, title: str, until: int | None = None) -> None:
    """Accuracy (log scale) and falls against env steps, from an eval.csv."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in read_eval_curve(csv_path) if until is None or int(r["iteration"]) <= until]
    if not rows:
        return
    steps = np.array([float(r["env_steps"]) for r in rows]) / 1e6
    acc = np.array([float(r["accuracy"] or "nan") for r in rows])  # empty: every rollout fell first
    falls = np.array([100 * float(r["falls"]) / max(1, float(r["rollouts"])) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, acc, "o-", color="tab:blue", markersize=3)
    ax.set_yscale("log")
    ax.set_xlabel("env steps (millions)")
    ax.set_ylabel(f"accuracy (seed {rows[0]['seed']}, {rows[0]['rollouts']} rollouts)", color="tab:blue")
    ax.grid(True, which="both", alpha=0.3)
    ax2 = ax.twinx()
    ax2.plot(steps, falls, color="tab:red", alpha=0.5)
    ax2.set_ylabel("falls per 100 rollouts", color="tab:red")
    ax2.set_ylim(bottom=0)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


class _IterationHook:
    """SkillBlender's bookkeeping after every iteration of rsl-rl's `OnPolicyRunner.learn()`,
    hooked onto its logger call: the progress row and bar, checkpoints in the run folder, the
    end of the critic warm-up, and the stop conditions. It leaves `learn()` by raising
    `_StopTraining`, so rsl-rl's own end-of-run save (into the TensorBoard folder) never runs."""

    def __init__(self, args, cfg, env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm):
        self.args, self.runner, self.out, self.stop = args, runner, out, stop
        self.end_it, self.env_steps, self.wall0 = start_it + iterations, env_steps, wall0
        self.last_it = start_it - 1
        # Control steps: all workers' envs, each PPO step `hold` of them (rsl.BlendingEnv).
        self.steps_per_iter = cfg["num_steps_per_env"] * runner.env.num_envs * cfg["actor"].get("hold", 1)
        self.deadline = time.time() + args.max_hours * 3600 if args.max_hours else None
        self.t_start = time.time()
        # Critic warm-up: a warm-started actor meets a fresh critic whose first value estimates are
        # noise; PPO steps on those advantages wrecked a copied walking policy within 2 iterations
        # (10/10 falls). Freezing the actor while the critic learns avoids that.
        self.warmup = getattr(args, "critic_warmup", 0) or 0
        self.warmup_end = start_it + self.warmup
        runner.alg.actor.requires_grad_(start_it >= self.warmup_end)
        # Its observation normaliser too: refined by the warm-up's rollouts, it moved a warm-started
        # reaching policy's statistics by up to 0.08 in 100 iterations, and what a frozen actor
        # does with them (the BoxPush script over it: 0.0474 → 0.0559 m on seed 1).
        self.actor_norm = getattr(runner.alg.actor, "obs_normalizer", None)
        self.norm_until = getattr(self.actor_norm, "until", None)
        if start_it < self.warmup_end and hasattr(self.actor_norm, "until"):
            self.actor_norm.until = 0
        self.save_interval = cfg["save_interval"]
        self.curve = LearningCurve(out, env, cfg["eval"], args.threads) if cfg.get("eval", {}).get("interval") else None
        self.progress = open(out / PROGRESS, "a", newline="")
        self.writer = csv.writer(self.progress)
        self.console = sys.stdout  # learn() runs with stdout captured (rsl-rl's own printout)
        self.bar = tqdm(total=iterations, desc=args.skill, unit="it", dynamic_ncols=True)
        self.log = runner.logger.log
        runner.logger.log = self

    @property
    def wall(self) -> float:
        return self.wall0 + time.time() - self.t_start

    def __call__(self, *, it, collect_time, learn_time, **kw):
        logger = self.runner.logger
        self.log(it=it, collect_time=collect_time, learn_time=learn_time, **kw)  # TensorBoard etc.
        self.env_steps += self.steps_per_iter
        self.last_it = it
        mean_r = float(np.mean(logger.rewbuffer)) if logger.rewbuffer else float("nan")
        mean_l = float(np.mean(logger.lenbuffer)) if logger.lenbuffer else float("nan")
        sps = self.steps_per_iter / (collect_time + learn_time)
        self.writer.writerow([it, self.env_steps, f"{self.wall:.1f}", f"{mean_r:.4f}", f"{mean_l:.1f}", f"{sps:.0f}"])
        self.progress.flush()
        self.bar.update(1)
        self.bar.set_postfix(
            reward=f"{mean_r:.3f}",
            ep_len=f"{mean_l:.0f}",
            steps_s=f"{sps:.0f}",
            collect=f"{collect_time:.2f}s",
            learn=f"{learn_time:.2f}s",
        )
        if (it + 1) % self.save_interval == 0:
            _save(self.runner, self.out, self.env_steps, self.wall, keep=getattr(self.args, "keep_checkpoints", False))
        if self.curve is not None and (it + 1) % self.curve.interval == 0:
            row = self.curve.measure(self.runner, it, self.env_steps, self.wall)
            self.bar.write(curve_line(row), file=self.console)
        if it + 1 == self.warmup_end:
            self.runner.alg.actor.requires_grad_(True)
            if hasattr(self.actor_norm, "until"):
                self.actor_norm.until = self.norm_until
            self.bar.write(
                f"critic warm-up done after {self.warmup} iterations; training the actor too", file=self.console
            )
        if self.stop.signum:
            raise _StopTraining("interrupted")
        if it + 1 >= self.end_it:
            raise _StopTraining("finished")
        if self.deadline and time.time() > self.deadline:
            self.bar.write(f"--max-hours reached after iteration {it}; saving and exporting", file=self.console)
            raise _StopTraining("max-hours")

    def close(self):
        self.runner.logger.log = self.log
        self.bar.close()
        self.progress.close()


def _loop(args, cfg, env, rsl_env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm, torch):
    """The PPO iterations: rsl-rl's `OnPolicyRunner.learn()` with `_IterationHook`; returns the last
    completed iteration, env steps, wall time, why it ended, and the failure that stopped it (a
    lost Ray worker: the iterations completed before it are kept)."""
    from .ray_rollouts import WorkerLost

    hook = _IterationHook(args, cfg, env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm)
    reason = "interrupted" if stop.signum else "finished"  # a signal during set-up: train nothing
    failure = None
    runner.current_learning_iteration = start_it
    try:
        if not stop.signum:
            with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl's printout; the bar is the console
                # Random initial episode lengths spread resets and gait phases.
                runner.learn(iterations, init_at_random_ep_len=True)
    except _StopTraining as e:
        reason = e.reason
    except WorkerLost as e:
        reason, failure = "worker-lost", str(e)
        runner.current_learning_iteration = hook.last_it  # what the checkpoint holds
    finally:
        hook.close()
    return hook.last_it, hook.env_steps, hook.wall, reason, failure


def _read_progress(run: Path) -> list[dict]:
    try:
        with open(run / PROGRESS, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            columns = reader.fieldnames or []
    except OSError as e:
        raise CliError(f"cannot read {run / PROGRESS}: {e}") from None
    if not {"env_steps", "mean_reward", "mean_episode_length"} <= set(columns):
        raise CliError(f"{run / PROGRESS} is not an sb-train progress file (columns: {', '.join(columns) or 'none'})")
    return rows


def plot_curve(run: Path, png: Path, title: str, stages: list[dict] | None = None, until: int | None = None) -> None:
    """Mean return and episode length against env steps; `stages` (the sidecar's
    training.stages, for a policy trained in several runs) draws each run's start; `until`: the
    last iteration drawn (that of an exported checkpoint)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in _read_progress(run) if until is None or int(r["iteration"]) <= until]
    steps = np.array([float(r["env_steps"]) for r in rows]) / 1e6
    rew = np.array([float(r["mean_reward"]) for r in rows])
    length = np.array([float(r["mean_episode_length"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, rew, color="tab:blue")
    ax.set_xlabel("env steps (millions)")
    ax.set_ylabel("mean episode return", color="tab:blue")
    ax2 = ax.twinx()
    ax2.plot(steps, length, color="tab:orange", alpha=0.6)
    ax2.set_ylabel("mean episode length (steps)", color="tab:orange")
    ax.set_title(title)
    start = 0
    for i, st in enumerate(stages or []):
        if i > 0:  # each later run restarts its logging and usually widens the training distribution
            ax.axvline(start / 1e6, color="gray", linestyle="--", linewidth=0.8)
            ax.text(
                start / 1e6,
                ax.get_ylim()[1],
                f"stage {i + 1} ",
                va="top",
                ha="right",
                rotation=90,
                fontsize=8,
                color="gray",
            )
        start += st["env_steps"]
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def checkpoints_to_average(checkpoint: Path, count: int) -> list[Path]:
    """`checkpoint` (a kept `model_<iteration>.pt`) and the `count − 1` kept checkpoints before it
    in its folder, oldest first."""

    def iteration(p: Path) -> int | None:
        stem = p.stem.removeprefix("model_")
        return int(stem) if p.stem.startswith("model_") and stem.isdigit() else None

    last = iteration(checkpoint)
    if last is None:
        raise CliError(f"--average needs a kept checkpoint named model_<iteration>.pt, not {checkpoint.name}")
    kept = sorted(
        (it, p) for p in checkpoint.parent.glob("model_*.pt") if (it := iteration(p)) is not None and it <= last
    )
    if len(kept) < count:
        raise CliError(
            f"--average {count}: {checkpoint.parent} holds only {len(kept)} kept checkpoints up to iteration {last}"
        )
    return [p for _, p in kept[-count:]]


def average_actors(loaded: list[dict]) -> dict:
    """The last checkpoint with its actor's floating-point tensors (weights, observation
    normaliser) replaced by their mean over all of them. PPO's late checkpoints swing between
    neighbouring compromises (one tracks vx better, the next vy); the mean of a few is a smoother
    policy than any one of them (measured on walking's command grid)."""
    import torch

    actors = [c["actor_state_dict"] for c in loaded]
    if any(a.keys() != actors[-1].keys() for a in actors):
        raise CliError("cannot average checkpoints of different models")
    mean = {
        k: (torch.stack([a[k] for a in actors]).mean(0) if torch.is_floating_point(v) else v)
        for k, v in actors[-1].items()
    }
    return {**loaded[-1], "actor_state_dict": mean}


def export_checkpoint(run: Path, checkpoint: Path | None = None, dest: Path | None = None, average: int = 1) -> int:
    """Exports a checkpoint of `run` (default: its last, `checkpoint.pt`) as a policy into `dest`
    (default: `run/policy`, e.g. after an interrupted run); `average` > 1 exports the mean actor of
    that kept checkpoint and the ones before it ([`average_actors`]). Returns the checkpoint's
    iteration."""
    import torch

    from .export import export_actor

    checkpoint = checkpoint or run / CHECKPOINT
    if not checkpoint.is_file() or not (run / "config.json").is_file():
        raise CliError(
            f"{run} has no {checkpoint.name} and config.json"
            if checkpoint.parent == run
            else f"cannot export: {checkpoint} or {run / 'config.json'} does not exist"
        )
    if average < 1:
        raise CliError(f"--average must be at least 1, not {average}")
    paths = checkpoints_to_average(checkpoint, average) if average > 1 else [checkpoint]
    meta = _read_config(run)
    cfg = meta["train"]
    cfg["num_envs"] = 2
    cfg.pop("legs_on_walking", None)  # a training-time driver of the legs; the actor is all an export needs
    env, _, runner = _build(meta["skill"], cfg, meta["seed"], 1, run_dir=run if cfg.get("in_task") else None, root=run)
    try:
        each = [torch.load(p, weights_only=False, map_location="cpu") for p in paths]
        loaded = average_actors(each) if len(each) > 1 else each[0]
        runner.alg.load(loaded, None, True)
        _check_finite_actor(runner, checkpoint)
    except CliError:
        raise
    except Exception as e:  # noqa: BLE001 - torch raises many kinds; the message says which
        raise CliError(
            f"cannot load {checkpoint} into the {meta['skill']} run's model: {str(e).splitlines()[0]}"
        ) from None
    infos = loaded["infos"]
    extra = {"seed": meta["seed"], "wall_s": round(float(infos["wall_s"]), 1)}
    if len(each) > 1:
        extra["averaged_iterations"] = [int(c["iter"]) for c in each]
    export_actor(
        runner.alg.get_policy(),
        dest or run / "policy",
        env=env,
        iterations=int(loaded["iter"]) + 1,
        env_steps=int(infos["env_steps"]),
        extra=extra,
    )
    return int(loaded["iter"])


def _check_export_target(run: Path, to: Path) -> None:
    """`--to` is a new or empty folder, or a policy folder (whose policy files it replaces; other
    files such as a model card stay): never a foreign folder, checked before anything is written."""
    if to.exists() and not to.is_dir():
        raise CliError(f"--to {to} is a file, not a folder")
    if to.is_dir() and any(to.iterdir()) and not (to / "policy.json").is_file():
        raise CliError(
            f"--to {to} is not empty and holds no policy (policy.json); pick a new or empty folder, or a "
            "policy folder to replace"
        )
    if not (run / CONFIG).is_file():
        raise CliError(f"{run} is not an sb-train run (no {CONFIG})")
    try:  # a new folder is made now, so an unwritable place fails before any export work
        to.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"--to {to}: cannot create the folder ({e.strerror or e})") from None


def export(args) -> None:
    import shutil

    run, to = Path(args.run), Path(args.to)
    until = None
    _check_export_target(run, to)
    if args.checkpoint:
        # A numbered checkpoint (checkpoints/model_<it>.pt) straight into --to; run/policy is left alone.
        if args.from_checkpoint:
            raise CliError("--checkpoint FILE exports that checkpoint; --from-checkpoint the run's last one: pick one")
        _read_progress(run)
        to.mkdir(parents=True, exist_ok=True)
        until = export_checkpoint(run, Path(args.checkpoint), to, args.average)
    else:
        if args.average != 1:
            raise CliError(
                "--average averages kept checkpoints: pass --checkpoint RUN/checkpoints/model_<iteration>.pt"
            )
        if args.from_checkpoint:
            export_checkpoint(run)
        if not (run / "policy" / "policy.json").is_file():
            raise CliError(f"{run} has no exported policy (train it first, or pass --from-checkpoint)")
        _read_progress(run)  # checked before anything is copied
        from .export import PolicyError, load_policy

        try:
            load_policy(run / "policy")
        except PolicyError as e:
            raise CliError(f"{run / 'policy'}: {e}") from None
        copy_policy(run / "policy", to)
        if (run / "policy" / "skills").is_dir():  # a blender carries its frozen skills
            staged = to / ".skills.new"  # the new copies complete before the old ones go
            shutil.rmtree(staged, ignore_errors=True)
            shutil.copytree(run / "policy" / "skills", staged)
            shutil.rmtree(to / "skills", ignore_errors=True)
            os.replace(staged, to / "skills")
    meta = json.loads((to / "policy.json").read_text())
    plot_curve(run, to / "training_curve.png", f"{meta['env']}: PPO on CPU", meta["training"].get("stages"), until)
    if (run / EVAL_CURVE).is_file():  # the learning curve: sb-eval accuracy against env steps
        rows = [r for r in read_eval_curve(run / EVAL_CURVE) if until is None or int(r["iteration"]) <= until]
        buf = io.StringIO()
        w = csv.DictWriter(buf, EVAL_COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        _write_atomic(to / EVAL_CURVE, buf.getvalue())
        plot_eval_curve(to / EVAL_CURVE, to / "eval_curve.png", f"{meta['env']}: sb-eval accuracy")
    if args.onnx:
        from .onnx_export import export_onnx

        try:
            export_onnx(to)
        except ImportError as e:
            raise CliError(f"--onnx needs the {e.name} package: pip install -e .[onnx]") from None
    print(f"exported {run} to {to}" + (" (+ policy.onnx)" if args.onnx else ""))


def _run_args(s, what: str) -> None:
    s.add_argument(
        "--out",
        required=True,
        help="run directory (checkpoint, progress.csv, tensorboard, policy/); "
        "a new run needs a missing or empty folder",
    )
    s.add_argument(
        "--iterations",
        type=int,
        help=f"PPO iterations (default: the {what}'s config); with --resume, iterations to train more "
        "(default: up to the total the run was started for)",
    )
    s.add_argument("--num-envs", type=int, help=f"parallel envs (default: the {what}'s config, or the resumed run's)")
    s.add_argument("--seed", type=int, help=f"random seed (default: the {what}'s config, or the resumed run's)")
    s.add_argument(
        "--resume",
        help="run directory to continue from (usually the same as --out); its config.json "
        "is kept, and a flag that contradicts it is refused unless --change",
    )
    s.add_argument(
        "--change",
        action="store_true",
        help="with --resume: apply flags that differ from the run's config.json, recording each change "
        "in its sessions list",
    )
    s.add_argument(
        "--force",
        action="store_true",
        help="start a new run in a non-empty --out: what sb-train writes there (config.json, "
        "progress.csv, checkpoint.pt, checkpoints/, policy/, tensorboard/, skills/) is replaced",
    )
    s.add_argument("--threads", type=int, help="simulator threads (default: all cores)")
    s.add_argument(
        "--torch-threads",
        type=int,
        default=max(1, (os.cpu_count() or 2) // 2),
        help="torch intra-op threads (default: half the cores)",
    )
    s.add_argument("--max-hours", type=float, help="stop cleanly (save + export) after this wall time")
    s.add_argument(
        "--env",
        action="append",
        metavar="KEY=VALUE",
        help="env setting override, e.g. --env vx_max=1.5 or --env reward_scale.tracking_lin_vel=3.6 "
        "(repeatable; kept in config.json)",
    )
    s.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="training config override by dotted key, e.g. --set algorithm.desired_kl=0.005 or "
        "--set actor.distribution_cfg.init_std=0.5 (repeatable; kept in config.json)",
    )
    s.add_argument(
        "--critic-warmup",
        type=int,
        default=0,
        metavar="N",
        help="train only the critic for the first N iterations (actor frozen, its observation normaliser too): "
        "for --init-from, whose fresh critic would otherwise steer the copied actor with noise",
    )
    s.add_argument(
        "--keep-checkpoints",
        action="store_true",
        help="also keep every saved checkpoint as checkpoints/model_<iteration>.pt",
    )
    s.add_argument(
        "--logger",
        choices=["tensorboard", *LOG_WRITERS],
        help="where rsl-rl logs the training curves (default tensorboard, in <out>/tensorboard: "
        "`tensorboard --logdir <out>`); wandb and neptune need their package and login",
    )
    s.add_argument("--log-project", metavar="NAME", help="wandb / neptune project (default: skillblender)")
    s.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="collect the rollouts on N Ray actors, each with its share of --num-envs, its own seed "
        "(the run's + 1000·k) and --threads simulator threads (default 1); the learner stays rsl-rl's "
        "PPO in this process. Starts a local Ray instance unless --ray-address. Needs "
        "`pip install -e .[ray]`; docs/scaling.md",
    )
    s.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="with --workers: join this Ray cluster (e.g. 10.0.0.1:6379, or `auto` for the one "
        "`ray start --head` made on this machine)",
    )
    if what == "skill":
        s.add_argument(
            "--symmetry",
            action="store_true",
            help="h1_walking, h1_reaching: rsl-rl's symmetry extension with a left-right mirror loss (the policy "
            "must answer a mirrored observation with the mirrored action; skillblender/symmetry.py). "
            "Kept in config.json; a resumed run keeps it without the flag",
        )
        s.add_argument(
            "--legs-on-walking",
            metavar="DIR",
            help="other skills than walking: in a share of the episodes this exported walking policy "
            "drives the legs (standing, or one side-step of 0.6-1.2 s), as a blender that puts the "
            "legs on walking would (skillblender/compose.py). Copied into the run and kept in "
            "config.json; a resumed run keeps it without the flag",
        )
        s.add_argument(
            "--legs-share",
            type=float,
            metavar="P",
            help="with --legs-on-walking: the share of such episodes (default 0.5)",
        )
        s.add_argument(
            "--in-task",
            metavar="TASK",
            help="train the skill inside TASK's scripted blend (`sb-eval --policy scripted`): the script "
            "gives the weights and subgoals, the other skills are the frozen ones in --task-skills, "
            "the reward is the task's (skillblender/in_task.py; pair it with --init-from the skill in "
            "--task-skills and --critic-warmup). Copied into the run and kept in config.json",
        )
        s.add_argument(
            "--task-skills",
            metavar="DIR",
            help="with --in-task: the folder of the skills the script blends (one subfolder per skill)",
        )
        s.add_argument(
            "--task-driver",
            metavar="POLICY",
            help="with --in-task: an exported blender of the task gives the weights and subgoals instead "
            "of its script (sb-eval's Rust inference, in its mirror), so the skill is trained for the "
            "blender that will use it; the other skills are still those in --task-skills. Copied "
            "into the run and kept in config.json; given on a --resume with --change, it switches the run's "
            "driver (from the script, say)",
        )


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        """One line (argparse prints the usage first), exit status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def main(argv=None) -> None:
    """Exit status: 0 finished (or stopped by --max-hours), 1 a run that had to stop (a lost Ray
    worker) after saving, 2 a usage error, 128 + signal when interrupted (130 Ctrl-C, 143 SIGTERM)
    after saving."""
    try:
        signum = _main(argv)
    except CliError as e:
        print(f"sb-train: error: {e}", file=sys.stderr)
        raise UsageExit(str(e)) from None
    except TrainingError as e:
        print(f"sb-train: error: {e}", file=sys.stderr)
        raise SystemExit(1) from None
    except KeyboardInterrupt:  # a second Ctrl-C, or one before the handler was installed
        print("sb-train: stopped at once; the run keeps its last checkpoint", file=sys.stderr)
        raise SystemExit(128 + signal.SIGINT) from None
    if signum:
        raise SystemExit(128 + signum)


def _main(argv) -> int:
    from .configs import SKILLS

    p = _Parser(prog="sb-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("skill", help="train a primitive skill with PPO")
    s.add_argument("skill", help=f"skill env: {', '.join(SKILLS)}")
    _run_args(s, "skill")
    s.add_argument("--init-from", help="start the actor from an exported policy directory (warm start)")
    t = sub.add_parser("task", help="train a task's blender policy over frozen skills with PPO")
    t.add_argument("skill", metavar="task", help=f"task env: {', '.join(TASKS)}")
    _run_args(t, "task")
    t.add_argument("--skills-dir", help="folder holding the frozen skill policies (default: assets/policies)")
    t.add_argument(
        "--variant",
        metavar="NAME",
        help="a row of the paper's tables instead of the recipe (configs.VARIANTS): ppo (a flat actor, "
        "no skills), scalar (one weight per skill), no_locomotion, no_manipulation (one skill); "
        "kept in config.json",
    )
    t.add_argument(
        "--init-from",
        help="start the blender from an exported blender over the same skills (warm "
        "start), e.g. a distilled one: python -m skillblender.distill",
    )
    e = sub.add_parser("export", help="copy a run's policy into a folder with its training curve")
    e.add_argument("run")
    e.add_argument("--to", required=True)
    e.add_argument(
        "--from-checkpoint",
        action="store_true",
        help="export the run's last checkpoint (for a run that was stopped before it finished)",
    )
    e.add_argument(
        "--checkpoint",
        metavar="FILE",
        help="export this checkpoint of the run instead, e.g. RUN/checkpoints/model_8449.pt (kept by "
        "--keep-checkpoints), with the training curve up to its iteration; RUN/policy is not touched",
    )
    e.add_argument(
        "--average",
        type=int,
        default=1,
        metavar="N",
        help="with --checkpoint model_<it>.pt: export the mean actor of that kept checkpoint and the N-1 "
        "kept before it (e.g. --average 4 over model_23100 … model_23250 at a save interval of 50); "
        "smooths PPO's swing between neighbouring checkpoints",
    )
    e.add_argument(
        "--onnx",
        action="store_true",
        help="also write policy.onnx: obs → actions in one graph (a blender with its frozen skills; "
        "needs `pip install -e .[onnx]`; run it with onnxruntime)",
    )
    args = p.parse_args(argv)
    if args.command == "skill" and args.skill not in SKILLS:
        p.error(f"unknown skill {args.skill!r} (known: {', '.join(SKILLS)})")
    if args.command == "task" and args.skill not in TASKS:
        p.error(f"unknown task {args.skill!r} (known: {', '.join(TASKS)})")
    if args.command == "export":
        export(args)
        return 0
    args.init_from = getattr(args, "init_from", None)
    return train(args, sys.argv[1:] if argv is None else argv)[1]


if __name__ == "__main__":
    main()
