"""One training session of a run (sb-train skill|task): the checks, a new run or a resumed one,
the PPO iterations with their bookkeeping, and the save and export at the end. The CLI is train.py;
the run folder's files are run_folder.py's."""

from __future__ import annotations

import contextlib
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

from . import _native, settings
from .build import build, freeze_normalizer, jump_start, warm_start
from .configs import TASKS, train_config
from .curves import LearningCurve, curve_line, restore_eval_curve
from .errors import CliError
from .ppo_loop import Iteration, ppo_iterations
from .run_folder import (
    CHECKPOINT,
    CONFIG,
    PROGRESS,
    PROGRESS_COLUMNS,
    check_finite_actor,
    check_new_out,
    put_back,
    read_config,
    restore_progress,
    save,
    set_aside,
    write_atomic,
)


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
        check_new_out(out, args.force)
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
        cfg = settings.requested_config(base, args)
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
        meta = read_config(resume)
        if meta["skill"] != args.skill:
            kind = "task" if meta["skill"] in TASKS else "skill"
            raise CliError(
                f"{resume} is a {meta['skill']} run, not {args.skill} "
                f"(sb-train {kind} {meta['skill']} --resume {resume})"
            )
        if out.resolve() != resume.resolve():
            check_new_out(out, args.force)
        # The saved config is the source of truth: flags may repeat it; changing it needs --change.
        cfg = settings.requested_config(meta["train"], args)
        changes = settings.changes(meta["train"], cfg)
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
    aside = set_aside(out) if replacing else None
    try:
        if resume is not None and out.resolve() != resume.resolve() and (resume / "skills").is_dir():
            # Resumed into another folder: the run's own skill copies (named relative to it) go along.
            shutil.copytree(resume / "skills", out / "skills", dirs_exist_ok=True)
        env, rsl_env, runner = build(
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
        put_back(aside, out)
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
            check_finite_actor(runner, resume / CHECKPOINT)
    except BaseException:
        put_back(aside, out)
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
        restore_progress(resume, out, start_it - 1)
        restore_eval_curve(resume, out, start_it - 1)
    else:
        write_atomic(out / PROGRESS, ",".join(PROGRESS_COLUMNS) + "\n")
    session.update(start_iteration=start_it, until_iteration=start_it + iterations)
    meta["sessions"].append(session)
    write_atomic(out / CONFIG, json.dumps(meta, indent=2) + "\n")
    if declaration := _native.task_declaration(args.skill):  # a declared task: the run carries it
        write_atomic(out / "task.json", declaration)

    last_it, env_steps, wall, reason, failure = _loop(
        args, cfg, env, rsl_env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm
    )
    if runner.logger.writer is not None:
        runner.logger.stop_logging_writer()
    if last_it >= start_it:  # something was trained in this session: keep it
        save(runner, out, env_steps, wall)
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
    write_atomic(out / CONFIG, json.dumps(meta, indent=2) + "\n")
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


# PPO steps of the initial policy whose observations set the normaliser for the jump start.
JUMP_START_STEPS = 24
# Seconds between progress lines when stderr is not a terminal.
LOG_LINE_S = 60.0


class _Bookkeeping:
    """SkillBlender's work after every PPO iteration: the progress row and bar, checkpoints in the
    run folder, the learning curve, the end of the critic warm-up; `after()` says why the session
    stops there (None: it goes on)."""

    def __init__(self, args, cfg, env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm):
        self.args, self.runner, self.out, self.stop = args, runner, out, stop
        self.start_it, self.iterations, self.end_it = start_it, iterations, start_it + iterations
        self.env_steps, self.wall0 = env_steps, wall0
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
        self.console = sys.stdout  # the loop runs with stdout captured (rsl-rl's logger prints)
        # A terminal gets a bar redrawn in place; a log file (`nohup … > run.log`, CI) a plain line
        # a minute instead, which `tail` and `grep` can read.
        self.log_lines = not sys.stderr.isatty()
        self.next_line = 0.0
        self.bar = tqdm(total=iterations, desc=args.skill, unit="it", dynamic_ncols=True, disable=self.log_lines)

    @property
    def wall(self) -> float:
        return self.wall0 + time.time() - self.t_start

    def after(self, done: Iteration) -> str | None:
        logger, it = self.runner.logger, done.it
        self.env_steps += self.steps_per_iter
        self.last_it = it
        mean_r = float(np.mean(logger.rewbuffer)) if logger.rewbuffer else float("nan")
        mean_l = float(np.mean(logger.lenbuffer)) if logger.lenbuffer else float("nan")
        sps = self.steps_per_iter / (done.collect_s + done.learn_s)
        self.writer.writerow([it, self.env_steps, f"{self.wall:.1f}", f"{mean_r:.4f}", f"{mean_l:.1f}", f"{sps:.0f}"])
        self.progress.flush()
        self.bar.update(1)
        self.bar.set_postfix(
            reward=f"{mean_r:.3f}",
            ep_len=f"{mean_l:.0f}",
            steps_s=f"{sps:.0f}",
            collect=f"{done.collect_s:.2f}s",
            learn=f"{done.learn_s:.2f}s",
        )
        if self.log_lines and (time.time() >= self.next_line or it + 1 >= self.end_it):
            self.next_line = time.time() + LOG_LINE_S
            print(self._progress_line(it, mean_r, mean_l, sps), file=sys.stderr, flush=True)
        if (it + 1) % self.save_interval == 0:
            save(self.runner, self.out, self.env_steps, self.wall, keep=getattr(self.args, "keep_checkpoints", False))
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
            return "interrupted"
        if it + 1 >= self.end_it:
            return "finished"
        if self.deadline and time.time() > self.deadline:
            self.bar.write(f"--max-hours reached after iteration {it}; saving and exporting", file=self.console)
            return "max-hours"
        return None

    def _progress_line(self, it: int, mean_r: float, mean_l: float, sps: float) -> str:
        done, total = it + 1 - self.start_it, self.iterations
        per_it = (time.time() - self.t_start) / done
        eta = per_it * (total - done)
        return (
            f"{self.args.skill}: iteration {it} ({done}/{total}, {100 * done / total:.0f} %), "
            f"{self.env_steps / 1e6:.2f} M env steps, {per_it:.2f} s/it, ETA {eta / 60:.0f} min; "
            f"reward {mean_r:.3f}, episode {mean_l:.0f} steps, {sps:.0f} env steps/s"
        )

    def close(self):
        self.bar.close()
        self.progress.close()


def _loop(args, cfg, env, rsl_env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm):
    """The PPO iterations (ppo_loop) with their bookkeeping; returns the last completed iteration,
    env steps, wall time, why it ended, and the failure that stopped it (a lost Ray worker: the
    iterations completed before it are kept)."""
    from .ray_rollouts import WorkerLost

    book = _Bookkeeping(args, cfg, env, runner, out, start_it, iterations, env_steps, wall0, stop, tqdm)
    reason = "interrupted" if stop.signum else "finished"  # a signal during set-up: train nothing
    failure = None
    runner.current_learning_iteration = start_it
    try:
        if not stop.signum:
            with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl's logger prints; the bar is the console
                for done in ppo_iterations(runner, iterations):
                    if (reason := book.after(done)) is not None:
                        break
    except WorkerLost as e:
        reason, failure = "worker-lost", str(e)
        runner.current_learning_iteration = book.last_it  # what the checkpoint holds
    finally:
        book.close()
    return book.last_it, book.env_steps, book.wall, reason, failure
