"""sb-train: PPO training on CPU (rsl-rl-lib) of the primitive skills and of the blender policies
of the high-level tasks, with checkpoints and resume.

    sb-train skill h1_reaching --out runs/reaching [--iterations N] [--num-envs M] [--seed S]
    sb-train task far_reach --out runs/far_reach [--skills-dir assets/policies]   # blender
    sb-train skill h1_reaching --out runs/reaching --resume runs/reaching   # continue a run
    sb-train export runs/reaching --to assets/policies/h1_reaching          # policy + curve
    sb-train skill h1_walking --out runs/w2 --init-from assets/policies/h1_walking  # warm start
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .configs import train_config

CHECKPOINT = "checkpoint.pt"
PROGRESS = "progress.csv"


def _build(name: str, cfg: dict, seed: int, threads: int | None, skills_dir: Path | None = None,
           run_dir: Path | None = None):
    import torch
    from rsl_rl.runners import OnPolicyRunner

    from . import make
    from .configs import is_task
    from .paths import policies_dir
    from .rsl import RslRlEnv

    torch.manual_seed(seed)
    np.random.seed(seed)
    env = make(name, cfg["num_envs"], seed=seed, threads=threads, **cfg.get("env_overrides", {}))
    if is_task(name) and "skills" not in cfg["actor"]:
        # A new blender run copies its frozen skills into the run: resuming or exporting it later
        # uses exactly these, whatever happens to assets/policies meanwhile.
        import shutil

        root = Path(skills_dir) if skills_dir else policies_dir()
        paths = []
        for s in env.task_skills:
            src = root / s
            if not (src / "policy.json").is_file():
                sys.exit(f"error: skill policy {src} not found (train it, or pass --skills-dir)")
            dst = (run_dir / "skills" / s) if run_dir else src
            if run_dir:
                dst.mkdir(parents=True, exist_ok=True)
                for f in ("policy.json", "policy.safetensors"):
                    shutil.copy(src / f, dst / f)
            paths.append(str(dst.resolve()))
        cfg["actor"]["skills"] = paths
        cfg["actor"]["task_goal_dim"] = env.obs_layout["goal"].stop
    rsl_env = RslRlEnv(env)
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model summaries
        runner = OnPolicyRunner(rsl_env, cfg, log_dir=None, device="cpu")
    return env, rsl_env, runner


def warm_start(actor, policy_dir: Path, env) -> None:
    """Copies an exported policy's weights and normaliser into a fresh actor (the critic and the
    optimizer start fresh): continues a skill across sessions when only the export survived."""
    import torch

    from .export import PolicyError, load_policy

    try:
        p = load_policy(policy_dir)
    except PolicyError as e:
        sys.exit(f"error: --init-from: {e}")
    if p.meta["env"] != env.name or p.obs_dim != env.num_obs:
        sys.exit(f"error: --init-from {policy_dir} is a {p.meta['env']} policy with {p.obs_dim} inputs, "
                 f"not {env.name} with {env.num_obs}")
    linears = [m for m in actor.mlp if isinstance(m, torch.nn.Linear)]
    if [linears[0].in_features] + [l.out_features for l in linears] != p.meta["layers"]:
        sys.exit(f"error: --init-from {policy_dir} has layers {p.meta['layers']}, the config builds others")
    with torch.no_grad():
        for layer, w, b in zip(linears, p.weights, p.biases):
            layer.weight.copy_(torch.from_numpy(w))
            layer.bias.copy_(torch.from_numpy(b))
        norm = actor.obs_normalizer
        norm._mean.copy_(torch.from_numpy(p.mean).reshape(norm._mean.shape))
        norm._std.copy_(torch.from_numpy(p.std).reshape(norm._std.shape))
        norm._var.copy_(norm._std ** 2)
        norm.count.fill_(10 ** 7)  # a long history: new data refines instead of replacing it


def _set_config(cfg: dict, kv: str) -> None:
    """Applies one `--set a.b.c=VALUE` override to the runner config (VALUE read as JSON, else text);
    only keys the config already has can be set, so a typo is an error instead of a silent no-op."""
    key, sep, raw = kv.partition("=")
    if not sep:
        sys.exit(f"error: --set {kv!r}: expected KEY=VALUE, e.g. algorithm.desired_kl=0.005")
    *parents, leaf = key.split(".")
    node = cfg
    for k in parents:
        if not isinstance(node.get(k), dict):
            sys.exit(f"error: --set {kv!r}: the config has no section {k!r}")
        node = node[k]
    if leaf not in node:
        sys.exit(f"error: --set {kv!r}: unknown key {leaf!r} (known here: {', '.join(node)})")
    try:
        node[leaf] = json.loads(raw)
    except json.JSONDecodeError:
        node[leaf] = raw


def _save(runner, out: Path, env_steps: int, wall: float, keep: bool = False) -> None:
    tmp = out / (CHECKPOINT + ".tmp")
    runner.save(str(tmp), infos={"env_steps": env_steps, "wall_s": wall})
    if keep:  # a numbered copy per save, for choosing a checkpoint afterwards (as legged_gym's model_N.pt)
        (out / "checkpoints").mkdir(exist_ok=True)
        shutil.copy(tmp, out / "checkpoints" / f"model_{runner.current_learning_iteration + 1}.pt")
    os.replace(tmp, out / CHECKPOINT)


def _stop_on_signals() -> None:
    """Ctrl-C and `kill` (SIGTERM) both stop a run cleanly: save, export, exit. Background jobs
    start with SIGINT ignored, so the handler is installed explicitly."""
    import signal

    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


def train(args) -> Path:
    import torch
    from tqdm import tqdm

    _stop_on_signals()
    out = Path(args.out)
    resume = Path(args.resume) if args.resume else None
    if resume is not None and not (resume / CHECKPOINT).is_file():
        sys.exit(f"error: cannot resume: {resume / CHECKPOINT} does not exist")
    if resume is None and (out / CHECKPOINT).exists():
        sys.exit(f"error: {out} already holds a run; pass --resume {out} to continue it or pick a new --out")
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.torch_threads)

    cfg = train_config(args.skill)
    for kv in getattr(args, "env", None) or []:
        key, _, value = kv.partition("=")
        try:
            cfg.setdefault("env_overrides", {})[key] = float(value)
        except ValueError:
            sys.exit(f"error: --env {kv!r}: expected KEY=NUMBER")
    for kv in getattr(args, "set", None) or []:
        _set_config(cfg, kv)
    if args.num_envs:
        cfg["num_envs"] = args.num_envs
    iterations = cfg["max_iterations"] if args.iterations is None else args.iterations
    seed = cfg["seed"] if args.seed is None else args.seed
    if resume is not None and (resume / "config.json").is_file():
        # The frozen skills a run started with stay its skills (their copies are exported with it).
        cfg["actor"] = json.loads((resume / "config.json").read_text())["train"]["actor"]
    env, rsl_env, runner = _build(args.skill, cfg, seed, args.threads, getattr(args, "skills_dir", None), out)
    runner.logger.log_dir = str(out / "tensorboard")

    env_steps, wall0, start_it = 0, 0.0, 0
    if args.init_from:
        warm_start(runner.alg.actor, Path(args.init_from), env)
    if resume is not None:
        infos = runner.load(str(resume / CHECKPOINT))
        env_steps, wall0 = int(infos["env_steps"]), float(infos["wall_s"])
        start_it = runner.current_learning_iteration + 1
    (out / "config.json").write_text(json.dumps({"skill": args.skill, "seed": seed, "train": cfg}, indent=2))

    # Random initial episode lengths spread resets and gait phases (as rsl-rl's runner does).
    rsl_env.episode_length_buf = torch.randint(0, env.max_episode_length, (env.num_envs,))
    obs = rsl_env.get_observations()
    alg, logger = runner.alg, runner.logger
    alg.train_mode()
    with contextlib.redirect_stdout(io.StringIO()):
        logger.init_logging_writer()
    new_file = not (out / PROGRESS).exists()
    progress = open(out / PROGRESS, "a", newline="")
    writer = csv.writer(progress)
    if new_file:
        writer.writerow(["iteration", "env_steps", "wall_s", "mean_reward", "mean_episode_length", "steps_per_s"])
    steps_per_iter = cfg["num_steps_per_env"] * env.num_envs
    deadline = time.time() + args.max_hours * 3600 if args.max_hours else None
    t_start = time.time()
    bar = tqdm(range(start_it, start_it + iterations), desc=args.skill, unit="it", dynamic_ncols=True)
    it = start_it - 1
    # Critic warm-up: a warm-started actor meets a fresh critic whose first value estimates are
    # noise; PPO steps on those advantages wrecked a copied walking policy within 2 iterations
    # (10/10 falls). Freezing the actor while the critic learns avoids that.
    warmup_end = start_it + (getattr(args, "critic_warmup", 0) or 0)
    alg.actor.requires_grad_(start_it >= warmup_end)
    try:
        for it in bar:
            if it == warmup_end and warmup_end > start_it:
                alg.actor.requires_grad_(True)
                bar.write(f"critic warm-up done after {it - start_it} iterations; training the actor too")
            t0 = time.time()
            with torch.inference_mode():
                for _ in range(cfg["num_steps_per_env"]):
                    actions = alg.act(obs)
                    obs, rewards, dones, extras = rsl_env.step(actions)
                    alg.process_env_step(obs, rewards, dones, extras)
                    logger.process_env_step(rewards, dones, extras, None)
                collect = time.time() - t0
                alg.compute_returns(obs)
            t1 = time.time()
            losses = alg.update()
            learn = time.time() - t1
            runner.current_learning_iteration = it
            env_steps += steps_per_iter
            with contextlib.redirect_stdout(io.StringIO()):  # tensorboard only; the bar is the console
                logger.log(it=it, start_it=start_it, total_it=start_it + iterations, collect_time=collect,
                           learn_time=learn, loss_dict=losses, learning_rate=alg.learning_rate,
                           action_std=alg.get_policy().output_std, rnd_weight=None)
            mean_r = float(np.mean(logger.rewbuffer)) if logger.rewbuffer else float("nan")
            mean_l = float(np.mean(logger.lenbuffer)) if logger.lenbuffer else float("nan")
            sps = steps_per_iter / (collect + learn)
            wall = wall0 + time.time() - t_start
            writer.writerow([it, env_steps, f"{wall:.1f}", f"{mean_r:.4f}", f"{mean_l:.1f}", f"{sps:.0f}"])
            progress.flush()
            bar.set_postfix(reward=f"{mean_r:.3f}", ep_len=f"{mean_l:.0f}", steps_s=f"{sps:.0f}",
                            collect=f"{collect:.2f}s", learn=f"{learn:.2f}s")
            if (it + 1) % cfg["save_interval"] == 0:
                _save(runner, out, env_steps, wall, keep=getattr(args, "keep_checkpoints", False))
            if deadline and time.time() > deadline:
                bar.write(f"--max-hours reached after iteration {it}; saving and exporting")
                break
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: keep what was learned (this iteration is dropped)
        it -= 1
        bar.write(f"interrupted; saving and exporting after iteration {it}")
    bar.close()
    progress.close()
    wall = wall0 + time.time() - t_start
    _save(runner, out, env_steps, wall)
    if logger.writer is not None:
        logger.stop_logging_writer()
    from .export import export_actor
    export_actor(runner.alg.get_policy(), out / "policy", env=env, iterations=it + 1, env_steps=env_steps,
                 extra={"seed": seed, "wall_s": round(wall, 1)})
    print(f"done: {it + 1} iterations, {env_steps:,} env steps, {wall / 3600:.2f} h; policy in {out / 'policy'}")
    return out


def plot_curve(run: Path, png: Path, title: str, stages: list[dict] | None = None) -> None:
    """Mean return and episode length against env steps; `stages` (the sidecar's
    training.stages, for a policy trained in several runs) draws each run's start."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(run / PROGRESS)))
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
            ax.text(start / 1e6, ax.get_ylim()[1], f"stage {i + 1} ", va="top", ha="right", rotation=90,
                    fontsize=8, color="gray")
        start += st["env_steps"]
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def export_checkpoint(run: Path) -> None:
    """Re-exports `run/policy` from the run's last checkpoint (e.g. after an interrupted run)."""
    import torch

    from .export import export_actor

    if not (run / CHECKPOINT).is_file() or not (run / "config.json").is_file():
        sys.exit(f"error: {run} has no {CHECKPOINT} and config.json")
    meta = json.loads((run / "config.json").read_text())
    cfg = meta["train"]
    cfg["num_envs"] = 2
    env, _, runner = _build(meta["skill"], cfg, meta["seed"], 1)
    loaded = torch.load(run / CHECKPOINT, weights_only=False, map_location="cpu")
    runner.alg.load(loaded, None, True)
    infos = loaded["infos"]
    export_actor(runner.alg.get_policy(), run / "policy", env=env, iterations=int(loaded["iter"]) + 1,
                 env_steps=int(infos["env_steps"]), extra={"seed": meta["seed"], "wall_s": round(float(infos["wall_s"]), 1)})


def export(args) -> None:
    import shutil

    run, to = Path(args.run), Path(args.to)
    if args.from_checkpoint:
        export_checkpoint(run)
    if not (run / "policy" / "policy.json").is_file():
        sys.exit(f"error: {run} has no exported policy (train it first, or pass --from-checkpoint)")
    to.mkdir(parents=True, exist_ok=True)
    for f in ("policy.json", "policy.safetensors"):
        shutil.copy(run / "policy" / f, to / f)
    if (run / "policy" / "skills").is_dir():  # a blender carries its frozen skills
        shutil.rmtree(to / "skills", ignore_errors=True)
        shutil.copytree(run / "policy" / "skills", to / "skills")
    meta = json.loads((to / "policy.json").read_text())
    plot_curve(run, to / "training_curve.png", f"{meta['env']}: PPO on CPU", meta["training"].get("stages"))
    print(f"exported {run} to {to}")


def _run_args(s, what: str) -> None:
    s.add_argument("--out", required=True, help="run directory (checkpoint, progress.csv, tensorboard, policy/)")
    s.add_argument("--iterations", type=int, help=f"PPO iterations (default: the {what}'s config)")
    s.add_argument("--num-envs", type=int, help=f"parallel envs (default: the {what}'s config)")
    s.add_argument("--seed", type=int, help=f"random seed (default: the {what}'s config)")
    s.add_argument("--resume", help="run directory to continue from (usually the same as --out)")
    s.add_argument("--threads", type=int, help="simulator threads (default: all cores)")
    s.add_argument("--torch-threads", type=int, default=max(1, (os.cpu_count() or 2) // 2),
                   help="torch intra-op threads (default: half the cores)")
    s.add_argument("--max-hours", type=float, help="stop cleanly (save + export) after this wall time")
    s.add_argument("--env", action="append", metavar="KEY=VALUE",
                   help="env setting override, e.g. --env vx_max=1.5 or --env reward_scale.tracking_lin_vel=3.6 "
                        "(repeatable; kept in config.json)")
    s.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="training config override by dotted key, e.g. --set algorithm.desired_kl=0.005 or "
                        "--set actor.distribution_cfg.init_std=0.5 (repeatable; kept in config.json)")
    s.add_argument("--critic-warmup", type=int, default=0, metavar="N",
                   help="train only the critic for the first N iterations (actor frozen): for --init-from, "
                        "whose fresh critic would otherwise steer the copied actor with noise")
    s.add_argument("--keep-checkpoints", action="store_true",
                   help="also keep every saved checkpoint as checkpoints/model_<iteration>.pt")


def main(argv=None) -> None:
    from .configs import SKILLS, TASKS

    p = argparse.ArgumentParser(prog="sb-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("skill", help="train a primitive skill with PPO")
    s.add_argument("skill", help=f"skill env: {', '.join(SKILLS)}")
    _run_args(s, "skill")
    s.add_argument("--init-from", help="start the actor from an exported policy directory (warm start)")
    t = sub.add_parser("task", help="train a task's blender policy over frozen skills with PPO")
    t.add_argument("skill", metavar="task", help=f"task env: {', '.join(TASKS)}")
    _run_args(t, "task")
    t.add_argument("--skills-dir", help="folder holding the frozen skill policies (default: assets/policies)")
    e = sub.add_parser("export", help="copy a run's policy into a folder with its training curve")
    e.add_argument("run")
    e.add_argument("--to", required=True)
    e.add_argument("--from-checkpoint", action="store_true",
                   help="export the run's last checkpoint (for a run that was stopped before it finished)")
    args = p.parse_args(argv)
    if args.command == "skill" and args.skill not in SKILLS:
        p.error(f"unknown skill {args.skill!r} (known: {', '.join(SKILLS)})")
    if args.command == "task" and args.skill not in TASKS:
        p.error(f"unknown task {args.skill!r} (known: {', '.join(TASKS)})")
    if args.command == "export":
        export(args)
    else:
        args.init_from = getattr(args, "init_from", None)
        train(args)


if __name__ == "__main__":
    main()
