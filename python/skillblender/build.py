"""A run built from its config: the env (with its mirror or memory), the rsl-rl view, the runner
(on Ray workers with `workers`), the frozen skills copied into the run; and what starts an actor
(the jump start of `actor.goal_passthrough`, a warm start from an exported policy)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from . import training_env
from .errors import CliError
from .run_folder import copy_policy


def build(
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

    torch.manual_seed(seed)
    np.random.seed(seed)
    if cfg.get("in_task"):
        return build_in_task(name, cfg, seed, threads, run_dir, workers)
    env = training_env.make_env(name, cfg, seed, threads, 1 if workers else cfg["num_envs"])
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
        paths = []
        for s in names:
            src = source / s
            if not (src / "policy.json").is_file():
                raise CliError(f"skill policy {src} not found (train it, or pass --skills-dir)")
            # A folder may hold another policy of a task skill (the ExBody row's walking, h1_walking_arms).
            if (skill := json.loads((src / "policy.json").read_text()).get("env")) not in env.task_skills:
                raise CliError(f"blend_skills: {src} is a {skill} policy; {name} blends {', '.join(env.task_skills)}")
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
    cfg = with_passthrough(resolved(cfg, root or run_dir), name)
    if workers:
        from . import ray_rollouts

        if legs:
            raise CliError("--legs-on-walking runs the walking policy in this process: it does not run with --workers")

        try:
            rsl_env = ray_rollouts.RayEnv(name, cfg, seed, workers, threads or 1, ray_address)
        except (ImportError, ValueError) as e:
            raise CliError(str(e)) from None
        except ray_rollouts.WorkerLost as e:
            raise CliError(f"--workers {workers}: {e} while starting; nothing was trained") from None
        if training_env.blends_in_env(name, cfg):
            cfg["actor"]["num_joints"] = env.num_actions
    else:
        rsl_env = training_env.rsl_env(name, env, cfg, run_dir)
    return env, rsl_env, training_env.new_runner(rsl_env, cfg)


def resolved(cfg: dict, root: Path | None) -> dict:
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


def with_passthrough(cfg: dict, task: str) -> dict:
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


def build_in_task(name: str, cfg: dict, seed: int, threads: int | None, run_dir: Path | None, workers: int):
    """`build` for `--in-task` (in_task.py): the env is the task's, PPO's actions the skill's inside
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
    task_env = task_env_for_script(training_env.make_env(spec["task"], cfg, seed, threads, cfg["num_envs"]))
    try:
        rsl_env = SkillInTaskEnv(task_env, name, src, driver)
    except (OSError, KeyError, ValueError) as e:
        raise CliError(f"--in-task {spec['task']}: {e}") from None
    skill_env = training_env.make_env(name, {}, seed, 1, 1)
    runner = training_env.new_runner(rsl_env, cfg)
    # The skill's observation normaliser stays as the skill was trained: the task shows it other
    # statistics (the script's subgoals in a push), and refining them moves every action the
    # skill takes, whatever PPO learns (measured with BoxPush's script over reaching).
    norm = runner.alg.get_policy().obs_normalizer
    if hasattr(norm, "until"):
        norm.until = 0
    return skill_env, rsl_env, runner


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
